"""The core run by the Python interpreter: the same functions and the same floating-point
operations as the compiled core, so the same bits, without compiling it.

A single run costs a few tenths of a second interpreted and about a minute to compile the
first time on a machine (docs/performance.md, the first run). So while the compiled core is
neither loaded in this process nor in numba's cache, a single run is interpreted; once the
interpreted runs of a process have taken INTERPRETED_BUDGET_S, the core is compiled (a long
loop of runs then pays the compile once). Studies call the compiled batch directly.

The core's functions are written so that both ways give the same bits: the math module's
functions (libm, as numba calls them) rather than numpy's ufuncs on floats (numpy's own SIMD
tanh, exp and tan differ from libm in the last bit), ``x * x`` and ``sqrt(x)`` rather than
``x ** 2`` and ``x ** 0.5``, and linear systems solved by LAPACK's dgesv through
``solve_linear`` (numba calls scipy's LAPACK; numpy links another). tests/test_interpret.py
checks the bits on every kind of run.

PITSIM_CORE=compiled or PITSIM_CORE=interpreted in the environment chooses one way for every
run; PITSIM_CORE=auto (the default) chooses as above; ``using(...)`` chooses for a thread.
"""

import contextlib
import functools
import os
import threading
import time
import types

import numpy as np

from pitsim.core._jit import DECLARED

__all__ = ["INTERPRETED_BUDGET_S", "MODES", "call", "compile_elsewhere", "compiled_ready",
           "interpreted", "mode", "using", "will_compile"]

INTERPRETED_BUDGET_S = 10.0  # interpreted CPU seconds a process spends before it compiles
MODES = ("auto", "compiled", "interpreted")
_spent = [0.0]  # interpreted CPU seconds spent by this process
_elsewhere = []  # the processes compiling the core for this one (compile_elsewhere)
_thread = threading.local()  # .mode: the choice of ``using`` in this thread


def mode() -> str:
    """The way this thread runs the core: ``using``'s choice, else PITSIM_CORE of the
    environment (auto, compiled or interpreted; auto if unset)."""
    chosen = getattr(_thread, "mode", None) or os.environ.get("PITSIM_CORE", "auto")
    chosen = chosen.strip().lower() or "auto"
    if chosen not in MODES:
        raise ValueError(f"PITSIM_CORE must be one of {', '.join(MODES)}, not {chosen!r}")
    return chosen


@contextlib.contextmanager
def using(chosen: str):
    """``with using("compiled"):`` the core calls of this thread run that way (auto,
    compiled or interpreted), whatever PITSIM_CORE says."""
    if chosen not in MODES:
        raise ValueError(f"the core's mode must be one of {', '.join(MODES)}, not {chosen!r}")
    given = getattr(_thread, "mode", None)
    _thread.mode = chosen
    try:
        yield
    finally:
        _thread.mode = given


@functools.cache
def _twins(count: int) -> dict:
    """id of each of the first ``count`` declared core functions (numba dispatchers) -> the
    same code as a Python function whose module globals name the interpreted version of
    every core function it calls (made again when a module imported later declared more)."""
    declared = [(d, d.py_func) for d in DECLARED[:count] if hasattr(d, "py_func")]
    spaces = {code.__module__: {} for _, code in declared}  # each module's twin globals
    twins = {}
    for dispatcher, code in declared:
        twin = types.FunctionType(code.__code__, spaces[code.__module__], code.__name__,
                                  code.__defaults__, code.__closure__)
        twin.__doc__, twin.__qualname__ = code.__doc__, code.__qualname__
        twin.__kwdefaults__ = code.__kwdefaults__
        twins[id(dispatcher)] = twin
    for _, code in declared:
        space = spaces[code.__module__]
        if not space:
            space.update({name: twins.get(id(value), value)
                          for name, value in code.__globals__.items()})
    return twins


def interpreted(function):
    """The Python version of a core function, calling the Python versions of the core
    functions it calls (``function`` itself where numba's JIT is disabled)."""
    return _twins(len(DECLARED)).get(id(function), function)


def compiled_ready(function) -> bool:
    """Whether calling the compiled ``function`` costs no compile: it is compiled in this
    process or numba's cache holds it."""
    if getattr(function, "overloads", None):
        return True
    try:  # a private attribute of numba's dispatcher: guarded
        index = function._cache._cache_file._index_path
    except AttributeError:
        return False
    return os.path.isfile(index)


def compile_elsewhere(process) -> None:
    """Another process (a subprocess.Popen) compiles the core into numba's cache for this
    one: while it runs, this process's runs stay interpreted whatever they cost (the budget
    waits), and each function runs compiled as soon as the cache holds it."""
    _elsewhere.append(process)


def _use_compiled(function) -> bool:
    """Whether ``call`` runs ``function`` compiled (the policy of the module docstring)."""
    chosen = mode()
    if chosen != "auto" or not hasattr(function, "py_func"):
        return chosen != "interpreted" and hasattr(function, "py_func")
    if compiled_ready(function):
        return True
    if any(process.poll() is None for process in _elsewhere):
        return False
    return _spent[0] >= INTERPRETED_BUDGET_S


def will_compile(function) -> bool:
    """Whether the next ``call(function, ...)`` compiles the core."""
    return _use_compiled(function) and not compiled_ready(function)


def call(function, *args):
    """``function(*args)`` for a core function: compiled where that costs no compile (or
    where PITSIM_CORE says so, or once this process has spent INTERPRETED_BUDGET_S of CPU
    interpreted), else interpreted, with the same result to the bit.

    Where the compiled core gives inf or NaN (numba's error_model="numpy": a division by
    zero, the square root of a negative number), Python raises (ZeroDivisionError,
    ValueError: math domain error); such a run is given to the compiled core, so that both
    ways end alike. numpy's warnings of the same cases are not shown, as compiled."""
    if _use_compiled(function):
        return function(*args)
    start = time.thread_time()
    try:
        with np.errstate(all="ignore"):
            return interpreted(function)(*args)
    except (ArithmeticError, ValueError) as exc:
        # a singular matrix raises LinAlgError (a ValueError) compiled too
        if mode() == "interpreted" or isinstance(exc, np.linalg.LinAlgError):
            raise
        _spent[0] = max(_spent[0], INTERPRETED_BUDGET_S)  # compiled from now on
        return function(*args)
    finally:
        _spent[0] += time.thread_time() - start
