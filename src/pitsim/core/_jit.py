"""The one place where the compilation options of the core are chosen."""

import contextlib

import numba
from numba import njit, types

from pitsim.core.cache import CACHE_FOLDER

__all__ = [
    "DECLARED",
    "JIT_OPTIONS",
    "OVERLOAD_OPTIONS",
    "core_njit",
    "inline_jit",
    "jit",
]

# error_model="numpy": a division by zero gives inf/NaN (which the run and the collision
# solve detect and report) instead of raising ZeroDivisionError deep inside the core
JIT_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}

# a numba overload is compiled into each caller and cached with it (no cache of its own)
OVERLOAD_OPTIONS = {k: v for k, v in JIT_OPTIONS.items() if k != "cache"}

# every function declared with core_njit, in the order of declaration (core.interpret runs
# them in the Python interpreter)
DECLARED = []

@contextlib.contextmanager
def _core_cache():
    """numba's cache folder set to CACHE_FOLDER while a core function is declared (numba
    places a function's cache when it is declared; other packages' functions keep theirs)."""
    if CACHE_FOLDER is None:
        yield
        return
    given = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(CACHE_FOLDER)
    try:
        yield
    finally:
        numba.config.CACHE_DIR = given


def core_njit(**options):
    """numba's njit with the core's options (JIT_OPTIONS and ``options``, e.g.
    parallel=True), cached in CACHE_FOLDER."""
    def declare(function):
        with _core_cache():
            dispatcher = njit(**JIT_OPTIONS, **options)(function)
        DECLARED.append(dispatcher)
        return dispatcher

    return declare


def jit(function):
    """A compiled core function, compiled once per kind of its arguments.

    numba types a constant argument of a compiled caller (a table channel, a car index, a
    literal False) as a literal type and would compile a function of its own for each value:
    has_table seven times, the bicycle model's RK4 twice, each with everything it calls. Here
    a call from compiled code is typed with the constants' plain types (int64, bool), so each
    function compiles once per kind of argument (docs/design.md, Numerics)."""
    dispatcher = core_njit()(function)
    if not hasattr(dispatcher, "get_call_template"):  # numba's JIT disabled: plain Python
        return dispatcher
    call_template = dispatcher.get_call_template

    def plain_call_template(args, kws):
        return call_template(tuple(types.unliteral(a) for a in args),
                             {k: types.unliteral(v) for k, v in kws.items()})

    dispatcher.get_call_template = plain_call_template
    return dispatcher


# small helpers inlined into their callers (numba IR): no call, which for an array argument
# would count a reference to it, and no compiled library of their own, which every caller's
# final optimisation would take in again (compile time grows with the depth of the calls)
inline_jit = core_njit(inline="always")
