"""Kernels compiled ahead of time, so that ``check`` starts without numba.

A kernel is a numba nopython function given one exact signature; its Python code is the
source of truth. The install compiles the kernels of ``KERNEL_MODULES`` into the extension
module ``maglevctl._aot`` with numba.pycc (setup.py calls :func:`extension`), each beside a
stamp of its code (bytecode, names, constants, and the values of the module constants it
reads, which numba compiles in) and the set of parameters it may write. At its first call a
:class:`Kernel` takes that compiled function when the extension imports and the stamp
matches the code it has now, and numba's JIT (``cache=True, nogil=True``) otherwise: after
an edit of the kernel or of a constant it reads until the next install, or where the install
could not compile (no numba or no C compiler at build time). A call whose arguments do not
match the signature exactly goes to the JIT too, and so does a read-only array where the
kernel may write: the compiled function reads its arguments unchecked (pycc's wrapper does
not look at dtypes or flags).

Why: importing numba and loading the first cached function is most of a short command's
time (docs/performance.md). ``run`` pays it for its simulation loop, which stays on the JIT
(compiled for the machine it runs on); ``check`` needs only these kernels, so it no longer
imports numba at all (tests/test_compiled.py holds it to that).

Signatures are numba's strings; arrays are C-contiguous (``f8[:, ::1]``), scalars ``i8``,
``f8`` or ``b1``. A kernel that calls another calls it by its module-level name; both are
compiled together.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import re
import types

import numpy as np

KERNEL_MODULES = (
    "maglevctl.physics.linear",
    "maglevctl.run.sites",
    "maglevctl.sim.excursions",
    "maglevctl.plan.fastpose",
    "maglevctl.check.predicted_current",
    "maglevctl.check.current",
)
"""The modules whose kernels the install compiles (those on the path of ``check``)."""

EXTENSION = "maglevctl._aot"

_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64), "i4": np.dtype(np.int32),
           "i1": np.dtype(np.int8), "b1": np.dtype(np.bool_)}
_ARRAY = re.compile(r"^(f8|i8|i4|i1|b1)\[((?::, )*)::1\]$")


def _split(signature: str) -> tuple[str, list[str]]:
    """'i8(f8[:, ::1], f8)' -> ('i8', ['f8[:, ::1]', 'f8'])."""
    ret, _, rest = signature.partition("(")
    args, depth, cur = [], 0, ""
    for ch in rest.rstrip()[:-1]:
        if ch == "," and depth == 0:
            args.append(cur.strip())
            cur = ""
            continue
        depth += (ch == "[") - (ch == "]")
        cur += ch
    if cur.strip():
        args.append(cur.strip())
    return ret.strip(), args


def _matcher(arg: str, written: bool):
    """A function of one argument: the value to pass to the compiled kernel, or None where
    the argument is not exactly of the type ``arg`` names (an array the kernel may write must
    be writeable too: numba's JIT refuses a read-only one, and pycc's code would write it)."""
    m = _ARRAY.match(arg)
    if m:
        dtype, ndim = _DTYPES[m.group(1)], m.group(2).count(":") + 1

        def array(x):
            if type(x) is not np.ndarray or x.dtype != dtype or x.ndim != ndim:
                return None
            f = x.flags
            return x if f.c_contiguous and f.aligned and (f.writeable or not written) else None

        return array
    if arg == "f8":
        return lambda x: float(x) if type(x) in (float, np.float64) else None
    if arg == "i8":
        return lambda x: int(x) if type(x) in (int, np.int64, np.int32) else None
    if arg == "b1":
        return lambda x: bool(x) if type(x) in (bool, np.bool_) else None
    raise ValueError(f"kernel argument type {arg!r} is not one of f8, i8, b1 or a C-contiguous array of them")


class Kernel:
    """A numba kernel with one exact signature (module docstring); call it as the function."""

    def __init__(self, fn, signature: str):
        self.py_func = fn
        self.signature = signature
        self.__name__ = fn.__name__
        self.__doc__ = fn.__doc__
        self.__module__ = fn.__module__
        self.export_name = f"{fn.__module__.removeprefix('maglevctl.').replace('.', '_')}__{fn.__name__.lstrip('_')}"
        args = _split(signature)[1]
        for a in args:
            _matcher(a, True)  # refuses what the compiled code could not take
        self._args = args
        self._aot = None
        self._match = ()
        self._resolved = False
        self._jit = None

    def _resolve(self) -> None:
        found = _compiled(self)
        if found is not None:  # the parameters it may write, as the install found them in its source
            self._aot, mask = found
            self._match = [_matcher(a, bool(mask >> i & 1)) for i, a in enumerate(self._args)]
        self._resolved = True

    def __call__(self, *args):
        if not self._resolved:
            self._resolve()
        if self._aot is not None and len(args) == len(self._match):
            conv = [m(a) for m, a in zip(self._match, args)]
            if not any(c is None for c in conv):
                return self._aot(*conv)
        return self.jit(*args)

    @property
    def compiled(self) -> bool:
        """True when calls that match the signature run the install's compiled function."""
        if not self._resolved:
            self._resolve()
        return self._aot is not None

    @property
    def jit(self):
        """numba's dispatcher of the function (imports numba; compiles or loads from its cache on call)."""
        if self._jit is None:
            self._jit = _njit(self.py_func)
        return self._jit

    def stamp(self) -> int:
        """63 bits of a hash of the signature, the code of this kernel and of those it calls
        (bytecode, names and constants, not line numbers: an edit elsewhere in the file keeps
        it) and the values of the module constants they read (numba compiles those in)."""
        h = hashlib.sha256(self.signature.encode())
        for fn in [self.py_func, *(k.py_func for k in _callees(self.py_func))]:
            h.update(_code_key(fn.__code__))
            names = fn.__code__.co_names
            for name in sorted(names):
                v = fn.__globals__.get(name)
                if isinstance(v, types.ModuleType):  # mod.CONST: the names it may give
                    for attr in sorted(names):
                        _hash_constant(h, f"{name}.{attr}", getattr(v, attr, None))
                elif hasattr(v, "py_func") and not isinstance(v, Kernel):  # a plain numba function it calls
                    h.update(_code_key(v.py_func.__code__))
                else:
                    _hash_constant(h, name, v)
        return int.from_bytes(h.digest()[:8], "little") >> 1


def _hash_constant(h, name: str, v) -> None:
    """Feed ``name`` and value ``v`` to hash ``h`` if it is a constant numba would compile in."""
    if isinstance(v, (bool, int, float, str, tuple)):
        h.update(f"{name}={v!r};".encode())
    elif isinstance(v, np.ndarray):
        h.update(f"{name}={v.dtype.str}{v.shape}".encode() + v.tobytes())


def _code_key(code) -> bytes:
    """What a code object computes: its bytecode, names and constants (nested code too)."""
    consts = b"".join(_code_key(c) if hasattr(c, "co_code") else repr(c).encode() + b"\0" for c in code.co_consts)
    return b"|".join([code.co_code, repr((code.co_names, code.co_varnames, code.co_argcount)).encode(), consts])


_SHAPE_ATTRS = ("shape", "ndim", "size", "dtype")


def _written(k: Kernel) -> set[int]:
    """The positions of ``k``'s array parameters it may write: every one but those it only
    reads element by element (all indices given, none a slice: a scalar, no view), asks the
    shape of, or passes where a kernel it calls does no more."""
    import ast
    import textwrap

    fn = k.py_func
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn))).body[0]
    params = [a.arg for a in tree.args.args]
    ndim = {p: m.group(2).count(":") + 1 for p, a in zip(params, k._args) if (m := _ARRAY.match(a))}
    parent = {ch: node for node in ast.walk(tree) for ch in ast.iter_child_nodes(node)}

    def only_read(node) -> bool:
        up = parent.get(node)
        if isinstance(node.ctx, ast.Store):
            return False
        if isinstance(up, ast.Attribute) and up.attr in _SHAPE_ATTRS:
            return True
        if isinstance(up, ast.Subscript) and up.value is node and isinstance(up.ctx, ast.Load):
            idx = up.slice.elts if isinstance(up.slice, ast.Tuple) else [up.slice]
            return len(idx) == ndim[node.id] and not any(isinstance(e, ast.Slice) for e in idx)
        if isinstance(up, ast.Call) and isinstance(up.func, ast.Name) and any(a is node for a in up.args):
            callee = fn.__globals__.get(up.func.id)
            j = next(i for i, a in enumerate(up.args) if a is node)
            return isinstance(callee, Kernel) and j not in _written(callee)
        return False

    out = {node.id for node in ast.walk(tree) if isinstance(node, ast.Name) and node.id in ndim and not only_read(node)}
    return {i for i, p in enumerate(params) if p in out}


def kernel(signature: str):
    """Decorator: the function as a :class:`Kernel` of ``signature``."""
    return lambda fn: Kernel(fn, signature)


def _callees(fn) -> list[Kernel]:
    """The kernels ``fn`` calls by global name, and those they call."""
    out, todo = [], [fn]
    while todo:
        f = todo.pop()
        for name in f.__code__.co_names:
            k = f.__globals__.get(name)
            if isinstance(k, Kernel) and k not in out:
                out.append(k)
                todo.append(k.py_func)
    return out


def _njit(fn, cache: bool = True):
    """numba's njit of ``fn``, its kernel globals replaced by their dispatchers."""
    import numba

    callees = {name: fn.__globals__[name] for name in fn.__code__.co_names
               if isinstance(fn.__globals__.get(name), Kernel)}
    if callees:
        g = dict(fn.__globals__)
        g.update({name: k.jit for name, k in callees.items()})
        fn = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    return numba.njit(cache=cache, nogil=True)(fn)


def _compiled(k: Kernel):
    """(the install's compiled function of ``k``, the bit mask of the parameters it may
    write), or None: no extension, or one built from other code."""
    try:
        mod = importlib.import_module(EXTENSION)
    except ImportError:
        return None
    fn, stamp, written = (getattr(mod, p + k.export_name, None) for p in ("", "stamp_", "written_"))
    if fn is None or stamp is None or written is None or stamp() != k.stamp():
        return None
    return fn, written()


def kernels() -> list[Kernel]:
    """Every kernel of KERNEL_MODULES, in a fixed order."""
    out = []
    for name in KERNEL_MODULES:
        mod = importlib.import_module(name)
        out += [v for _, v in sorted(vars(mod).items()) if isinstance(v, Kernel) and v.__module__ == name]
    return out


def extension():
    """The setuptools extension that compiles every kernel and its stamp (setup.py), or None
    where numba cannot build one here (no numba, no C compiler: its toolchain says so at
    once). Optional too: a compile that fails later leaves the install going. Either way the
    kernels then run on numba's JIT."""
    import sys

    try:
        from numba.pycc import CC

        cc = CC(EXTENSION.rpartition(".")[2])
        cc.verbose = False
        for k in kernels():
            cc.export(k.export_name, k.signature)(_njit(k.py_func, cache=False).py_func)
            cc.export("stamp_" + k.export_name, "i8()")(_constant(k.stamp()))
            cc.export("written_" + k.export_name, "i8()")(_constant(sum(1 << i for i in _written(k))))
        ext = cc.distutils_extension()
    except Exception as e:  # numba's toolchain raises RuntimeError, a missing numba ImportError
        print(f"maglevctl: the kernels of check are not compiled ahead of time ({type(e).__name__}: {e}); "
              "they will run on numba's JIT", file=sys.stderr)
        return None
    ext.name = EXTENSION
    ext.optional = True
    return ext


def _constant(value: int):
    """A function of no argument returning ``value`` (numba freezes the closure's constant)."""

    def stamp():
        return value

    return stamp
