"""Optional compilation of plain-float functions with numba (extra ``fast``), done lazily.

:func:`compile_family` takes a family of plain Python functions that call each other by
their global names (the robot loop's sampled-data solve, say) and returns numba-compiled
versions of the *same source*: each is rebuilt from its own code object in a namespace where
the family's names point at the compiled members, so nothing is written twice. Nothing here
imports numba until :func:`compile_family` is called, and without numba (or with the
environment variable ``TBGCONTROL_NO_JIT`` set) it returns the Python functions unchanged.

numba's on-disk cache (``cache=True``) makes the compile happen once per install; after it a
process pays numba's import (~0.3-0.5 s) and the cache load once, at the first call of
:func:`compile_family`, never inside a control tick. numba checks a cached function against
its own file only, not against the functions it calls (compiled into it) nor the constants
it reads from other modules: so each member's cache name carries a digest of the whole
family (the members' source files and the values of the constants they read), and an edit
anywhere in the family compiles it anew (stale cache files of the family are removed).
"""

from __future__ import annotations

import glob
import hashlib
import importlib.util
import inspect
import os
import types
from collections.abc import Callable
from typing import Any

__all__ = ["compile_family", "jit_available"]

_CACHE: dict[tuple[str, ...], dict[str, Callable[..., Any]]] = {}


def jit_available() -> bool:
    """True if numba is installed and ``TBGCONTROL_NO_JIT`` is not set."""
    if os.environ.get("TBGCONTROL_NO_JIT"):
        return False
    return importlib.util.find_spec("numba") is not None


def _register_math() -> None:
    """Teach numba the ``math`` functions it lacks that the family uses (``math.fmod``)."""
    if _CACHE.get(("math",)) is not None:
        return
    import math

    import numpy as np
    from numba.extending import overload

    # numba compares the signatures of these two: no annotations (they become strings)
    @overload(math.fmod)
    def _fmod(x, y):  # type: ignore[no-untyped-def]
        def impl(x, y):  # type: ignore[no-untyped-def]
            return np.fmod(x, y)  # C fmod, as math.fmod

        return impl

    _CACHE[("math",)] = {}


def compile_family(functions: list[Callable[..., Any]]) -> dict[str, Callable[..., Any]]:
    """Compiled versions of ``functions`` by name, or the functions themselves without numba.

    Parameters
    ----------
    functions : list of callables
        Plain Python functions of floats (numba's nopython subset). Calls among them by
        global name are routed to the compiled members; every other global keeps its value
        from the function's own module.

    Returns
    -------
    dict
        ``{name: callable}``; the same objects on every call (compiled once per process).
    """
    key = tuple(f"{f.__module__}.{f.__qualname__}" for f in functions)
    if key in _CACHE:
        return _CACHE[key]
    if not jit_available():
        out = {f.__name__: f for f in functions}
        _CACHE[key] = out
        return out
    import numba

    _register_math()
    names = {f.__name__ for f in functions}
    digest = family_digest(functions)
    envs: list[dict[str, Any]] = []
    out = {}
    for f in functions:
        env = dict(f.__globals__)
        envs.append(env)
        rebuilt = types.FunctionType(f.__code__, env, f.__name__, f.__defaults__, f.__closure__)
        rebuilt.__module__ = f.__module__
        rebuilt.__qualname__ = f"{f.__qualname__}_{digest}"  # numba's cache file name
        rebuilt.__doc__ = f.__doc__
        _remove_stale(f, digest)
        out[f.__name__] = numba.njit(cache=True, fastmath=False, error_model="numpy")(rebuilt)
    for env in envs:  # resolved when numba compiles, at the first call
        for name in names:
            env[name] = out[name]
    _CACHE[key] = out
    return out


def family_digest(functions: list[Callable[..., Any]]) -> str:
    """Eight hex digits that change with any member's source file or read constant."""
    h = hashlib.sha256()
    files = sorted({inspect.getfile(f) for f in functions})
    for path in files:
        with open(path, "rb") as fh:
            h.update(fh.read())
    for f in functions:
        h.update(f.__qualname__.encode())
        for name in f.__code__.co_names:
            value = f.__globals__.get(name)
            if isinstance(value, (bool, int, float, str, tuple)):
                h.update(f"{name}={value!r};".encode())
    return h.hexdigest()[:8]


def _remove_stale(f: Callable[..., Any], digest: str) -> None:
    """Remove numba cache files of ``f`` compiled for another digest of its family."""
    try:
        folder = os.path.join(os.path.dirname(inspect.getfile(f)), "__pycache__")
        mod = os.path.splitext(os.path.basename(inspect.getfile(f)))[0]
        pattern = os.path.join(folder, f"{mod}.{f.__qualname__}_" + "[0-9a-f]" * 8 + "-*.nb[ic]")
        for path in glob.glob(pattern):
            if f"_{digest}-" not in os.path.basename(path):
                os.remove(path)
    except OSError:  # a read-only install, a file another process removed: harmless
        pass
