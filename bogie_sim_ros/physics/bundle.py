"""Bundles of arrays that a numba kernel takes as one argument (``ModelData``, ``Work``).

A bundle is written like a namedtuple (``Work(M=..., D=...)``, ``work.M``) and is one with
``BOGIE_SIM_DISABLE_JIT=1``. Compiled, it is a numba StructRef: one reference-counted pointer
to the arrays, which it holds as views that are not reference counted (:func:`uncounted`).

Why not a namedtuple when compiled: numba passes a namedtuple by value and counts a reference to
each of its arrays at every call, inlined calls included (an atomic increment and decrement per
array). With ModelData and Work, dozens of arrays, passed to every piece of the step, those
counts would take a large share of the step's time (doc/benchmarks.md, "Offline step cost").
Passing a StructRef costs one count. Reading a field, and passing that array on or taking a
view of it, costs a count too, which numba cannot prove away in most of the step's loops; the
fields being views without a meminfo, each such count is a test of a null pointer instead of
an atomic operation.

The arrays' lifetime is the Python side's: a bundle is made from Python only
(:class:`ArrayBundle`), and its proxy holds the arrays for as long as it lives. Compiled code
gets the bundle from that proxy, for the length of a call. A kernel must not keep a bundle's
array beyond the call nor return one of its views to Python (a field returned whole comes back
as its numpy array, numba returning a view's ``parent``).

Python reads a compiled bundle's fields as plain attributes holding the same arrays (no
compiled getter per field); the arrays are shared, so an in-place change is seen on both
sides, and a field cannot be rebound (as in a namedtuple). A bundle made inside compiled code
and handed back to Python has no such view; none of the kernels returns one.
"""
from collections import namedtuple

from ._jit import JIT_ENABLED

__all__ = ['ArrayBundle', 'BundleType', 'define_bundle', 'namedtuple_bundle', 'uncounted']

if JIT_ENABLED:
    from numba.core import cgutils as _cgutils
    from numba.core import types as _types
    from numba.experimental import structref as _structref
    from numba.extending import intrinsic as _intrinsic

    def _uncounted_value(context, builder, typ, value):
        """``value`` of ``typ`` with every array in it (tuples recursively) given no meminfo."""
        if isinstance(typ, _types.Array):
            src = context.make_array(typ)(context, builder, value=value)
            dst = context.make_array(typ)(context, builder)
            for name in ('data', 'shape', 'strides', 'itemsize', 'nitems', 'parent'):
                setattr(dst, name, getattr(src, name))
            dst.meminfo = _cgutils.get_null_value(dst.meminfo.type)
            return dst._getvalue()
        if isinstance(typ, _types.BaseTuple):
            out = _cgutils.get_null_value(value.type)
            for k, ty in enumerate(typ.types):
                item = _uncounted_value(context, builder, ty, builder.extract_value(value, k))
                out = builder.insert_value(out, item, k)
            return out
        context.nrt.incref(builder, typ, value)     # returned as a new reference
        return value

    @_intrinsic
    def uncounted(typingctx, values):
        """Return the tuple ``values`` with its arrays as views that are not reference counted.

        A view without a meminfo: numba's count of it (at every field read, every array passed
        to a call) is a test of a null pointer, where a counted one is an atomic increment and
        decrement. The views keep ``parent``, the numpy array they came from, and do not keep it
        alive: the caller does (:class:`ArrayBundle` holds its arrays).
        """
        if not isinstance(values, _types.BaseTuple):
            return None

        def codegen(context, builder, signature, args):
            return _uncounted_value(context, builder, values, args[0])
        return values(values), codegen

    class BundleType(_types.StructRef):
        """Base of the numba types of the bundles: fields typed as given (no literals)."""

        def preprocess_fields(self, fields):
            """Return the fields with literal types widened (a field holds any value)."""
            return tuple((name, _types.unliteral(typ)) for name, typ in fields)

    class ArrayBundle(_structref.StructRefProxy):
        """Python side of a compiled bundle; subclasses are made by :func:`define_bundle`."""

        _arrays_type = None     # the namedtuple of the fields, set by define_bundle
        _factory = None         # compiled constructor (cached on disk), set by define_bundle

        def __new__(cls, *args, **kwargs):
            """Bundle the arrays, given by position or by name as for a namedtuple."""
            arrays = cls._arrays_type(*args, **kwargs)
            bundle = cls._factory(*arrays)
            # the fields as plain instance attributes: Python reads them at the speed of any
            # attribute (the state snapshots read them every publish period)
            vars(bundle).update(arrays._asdict())
            vars(bundle)['_arrays'] = arrays
            return bundle

        def __getattr__(self, name):
            """Explain a field missing on a bundle that compiled code made (no Python view)."""
            if name in type(self)._arrays_type._fields or name == '_arrays':
                raise AttributeError(f'{type(self).__name__} made in compiled code has no '
                                     'Python view of its fields')
            raise AttributeError(name)

        def __setattr__(self, name, value):
            """Refuse to rebind a field (as a namedtuple does): compiled code would not see it."""
            if name in type(self)._arrays_type._fields or name == '_arrays':
                raise AttributeError(f"can't set attribute {name!r} of {type(self).__name__}")
            super().__setattr__(name, value)

        @property
        def arrays(self):
            """The fields as a namedtuple (the same arrays)."""
            return self._arrays

        def _replace(self, **changes):
            """Return a new bundle with the named fields replaced (as namedtuple._replace)."""
            return type(self)(*self._arrays._replace(**changes))

        def __repr__(self):
            """Name the bundle and its fields."""
            return f'{type(self).__name__}({", ".join(type(self)._arrays_type._fields)})'

    def define_bundle(proxy_class, type_class, fields, factory):
        """Register ``type_class`` and make ``proxy_class`` its constructor (Python and numba).

        ``factory``: an ``njit`` function of the module that defines the bundle, ``def f(*a):
        return proxy_class(*uncounted(a))``: it is what Python calls to make a bundle, compiled
        once and cached (numba's own Python-side constructor is compiled anew in every
        process). Only Python calls it (the proxy holds the arrays the views point into).
        """
        _structref.register(type_class)
        _structref.define_proxy(proxy_class, type_class, list(fields))
        proxy_class._arrays_type = namedtuple(proxy_class.__name__ + 'Arrays', fields)
        proxy_class._factory = staticmethod(factory)

else:
    BundleType = object
    ArrayBundle = None

    def define_bundle(proxy_class, type_class, fields, factory):
        """Plain Python: the bundles are namedtuples (see the model module)."""
        raise RuntimeError('define_bundle needs numba')

    def uncounted(values):
        """Plain Python: nothing is counted; ``values`` as they are."""
        return values


def namedtuple_bundle(name: str, fields, doc: str):
    """Return the plain-Python bundle: a namedtuple ``name`` of ``fields``."""
    cls = namedtuple(name, fields)
    cls.__doc__ = doc
    return cls
