"""Baseline: the single-wheelset case with ``scipy.integrate.solve_ivp`` (RK45).

At the same accuracy as ours, as the wall-time ratio baseline / ours.
"""
import time

import numpy as np

from .common import config_path

__all__ = ['bench_baseline']


class _IvpModel:
    """The model as an explicit ODE for solve_ivp: what a user would write first.

    State [q, u] (all coordinates); the dependent ones (wheelset z and roll, frame pitch) are
    projected onto the constraints before each evaluation, as the model does after each step.
    Accelerations from the augmented Eq. (4) system ``[M C^T; C 0] [a; lambda] = [Q; Q_d]``
    with the creep forces explicit in Q. The creep forces need the normal loads, which follow
    from lambda: two fixed-point passes per evaluation, from the static wheel loads.
    No brake in this scenario, so no friction-torque model is needed.
    """

    def __init__(self, sim, passes=2):
        from ..physics import model as mdl
        self.mdl = mdl
        m = sim.model
        self.m = m
        self.n, self.nc, self.nw = m.n_coords, m.n_constraints, m.nw
        n, nc, nw = self.n, self.nc, self.nw
        self.lam0 = sim.state.tread_normal_loads.copy()
        self.cmd = sim.commands
        self.passes = passes
        self.work = m.new_work()
        self.out = np.zeros((nw, mdl.O_SIZE))
        self.A = np.zeros((n + nc, n + nc))
        self.rhs_vec = np.zeros(n + nc)
        self.nfev = 0

    def rhs(self, t, y):
        mdl, m, n = self.mdl, self.m, self.n
        self.nfev += 1
        q = y[:n].copy()
        u = y[n:].copy()
        mdl.project_dependent(q, u, m.data, self.work)
        loads = self.lam0.copy()
        w = self.work
        for k in range(self.passes):
            mdl.assemble(m.data, self.cmd, mdl.State(q, u, loads, self.out), w)
            A = self.A
            A[:n, :n] = w.M
            A[:n, n:] = w.C.T
            A[n:, :n] = w.C
            A[n:, n:] = 0.0
            self.rhs_vec[:n] = w.Q
            self.rhs_vec[n:] = w.Qd
            sol = np.linalg.solve(A, self.rhs_vec)
            if k + 1 < self.passes:
                mdl.normal_loads_from_multipliers(q, m.data, sol[n:], loads)
        return np.concatenate((u, sol[:n]))


def _lateral_samples(sim, n_samples, every):
    """[y, yaw] of wheelset 0 and the frame at each sample (advance ``every`` s between)."""
    from ..physics import model as mdl
    fb = mdl.NQB * sim.num_wheelsets
    idx = [mdl.IY, mdl.IYAW, fb + mdl.IY, fb + mdl.IYAW]
    rows = [sim.state.q[idx].copy()]
    for _ in range(n_samples):
        sim.advance(every)
        rows.append(sim.state.q[idx].copy())
    return np.array(rows)


def _rk45_at_accuracy(ivp, y0, duration, t_eval, idx, ref, target_err):
    """RK45 runs from loose to tight tolerance; the first whose error is <= target_err."""
    from scipy.integrate import solve_ivp
    n = ivp.n
    tried = []
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        # absolute tolerances: 1 mm (positions, rad) and 10 mm/s (velocities) times rtol
        atol = np.concatenate((np.full(n, rtol * 1e-3), np.full(n, rtol * 1e-2)))
        ivp.nfev = 0
        t0 = time.perf_counter()
        res = solve_ivp(ivp.rhs, (0.0, duration), y0, method='RK45', rtol=rtol, atol=atol,
                        t_eval=t_eval)
        wall = time.perf_counter() - t0
        if not res.success:
            tried.append({'rtol': rtol, 'failed': res.message})
            continue
        err = float(np.max(np.abs(res.y[idx].T - ref)))
        tried.append({'rtol': rtol, 'error_m': err, 'wall_s': wall, 'nfev': ivp.nfev})
        if err <= target_err:
            return tried[-1], tried
    return None, tried


def bench_baseline(rep, Simulation, quick):
    """solve_ivp (RK45) on the same single-wheelset case, at our accuracy; wall-time ratio.

    Accuracy: the largest deviation over the run (sampled every 10 ms) of the lateral
    displacement and yaw of the wheelset and the frame from a fine reference (our default
    integrator at 20 kHz). RK45 runs at rtol = 1e-3, 1e-4, ... until its deviation is no larger
    than ours; that run's wall time over ours is the ratio. Also done for the first-order
    ``semi_implicit`` integrator (``_semi_implicit`` figures).
    """
    from ..physics import model as mdl
    path = config_path('paper_fig07.yaml')
    duration = 1.0 if quick else 2.0   # the disturbance is at 0.4 s (10 m at 25 m/s)
    every = 0.01
    ns = round(duration / every)   # both Python floats: round() gives an int
    ref = _lateral_samples(Simulation.from_params_file(path, {'physics_rate': 20000.0}), ns,
                           every)
    sim = Simulation.from_params_file(path)
    ivp = _IvpModel(sim)
    y0 = np.concatenate((sim.state.q, sim.state.u))
    fb = mdl.NQB * sim.num_wheelsets
    idx = [mdl.IY, mdl.IYAW, fb + mdl.IY, fb + mdl.IYAW]
    t_eval = np.linspace(0.0, duration, ns + 1)
    rep.detail('baseline_duration_s', duration)
    for suffix, overrides in (('', {}), ('_semi_implicit', {'integrator': 'semi_implicit'})):
        ours_err = float(np.max(np.abs(
            _lateral_samples(Simulation.from_params_file(path, overrides), ns, every) - ref)))
        Simulation.from_params_file(path, overrides).advance(0.05)  # warm-up
        walls = []
        for _ in range(3):
            s = Simulation.from_params_file(path, overrides)
            t0 = time.perf_counter()
            s.advance(duration)
            walls.append(time.perf_counter() - t0)
        ours_wall = min(walls)
        chosen, tried = _rk45_at_accuracy(ivp, y0, duration, t_eval, idx, ref, ours_err)
        rep.detail(f'baseline{suffix}_ours_error_m', ours_err)
        rep.detail(f'baseline{suffix}_ours_wall_s', ours_wall)
        rep.detail(f'baseline{suffix}_tolerance_search', tried)
        rep.add(f'solve_ivp_error_ours{suffix}_um', ours_err * 1e6, 'um')
        if chosen is None:
            rep.add(f'solve_ivp_baseline_ratio{suffix}', float('nan'), 'x')
            continue
        rep.add(f'solve_ivp_rtol{suffix}', chosen['rtol'])
        rep.add(f'solve_ivp_error{suffix}_um', chosen['error_m'] * 1e6, 'um')
        rep.add(f'solve_ivp_nfev{suffix}', chosen['nfev'])
        rep.add(f'solve_ivp_baseline_ratio{suffix}', chosen['wall_s'] / ours_wall, 'x')
