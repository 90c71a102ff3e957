"""Small dense linear solves of the step (numba kernels, no LAPACK call overhead).

The step solves 6x6 body blocks and the m x m Schur complement of the constraints (m <= 10)
many times per millisecond; at that size a straight Gaussian elimination in compiled code is
cheaper than a call into LAPACK through numpy.
"""
from ._jit import njit

__all__ = ['gauss_solve', 'solve_block']


@njit
def gauss_solve(A, B):
    """Solve A X = B in place (B becomes X) by Gaussian elimination with partial pivoting.

    For the small dense blocks of the step (6x6 body blocks, the m x m Schur complement);
    returns False when a pivot vanishes (singular system).
    """
    return solve_block(A, 0, B, 0, A.shape[0], B.shape[1])


@njit
def solve_block(A, a0, B, b0, n, k):
    """Solve ``A[a0:a0+n, a0:a0+n] X = B[b0:b0+n, 0:k]`` in place, as :func:`gauss_solve`.

    The blocks are addressed by their offsets in the whole arrays rather than passed as
    slices: a slice is a new array view, with a reference count to take and drop, and the step
    solves dozens of blocks. Returns False when a pivot vanishes.
    """
    for c in range(n):
        piv = c
        big = abs(A[a0 + c, a0 + c])
        for r in range(c + 1, n):
            if abs(A[a0 + r, a0 + c]) > big:
                big = abs(A[a0 + r, a0 + c])
                piv = r
        if not big > 0.0:
            return False
        if piv != c:
            for j in range(n):
                A[a0 + c, a0 + j], A[a0 + piv, a0 + j] = A[a0 + piv, a0 + j], A[a0 + c, a0 + j]
            for j in range(k):
                B[b0 + c, j], B[b0 + piv, j] = B[b0 + piv, j], B[b0 + c, j]
        inv = 1.0 / A[a0 + c, a0 + c]
        for r in range(c + 1, n):
            f = A[a0 + r, a0 + c] * inv
            if f != 0.0:
                for j in range(c + 1, n):
                    A[a0 + r, a0 + j] -= f * A[a0 + c, a0 + j]
                for j in range(k):
                    B[b0 + r, j] -= f * B[b0 + c, j]
    for c in range(n - 1, -1, -1):
        inv = 1.0 / A[a0 + c, a0 + c]
        for j in range(k):
            s = B[b0 + c, j]
            for r in range(c + 1, n):
                s -= A[a0 + c, a0 + r] * B[b0 + r, j]
            B[b0 + c, j] = s * inv
    return True
