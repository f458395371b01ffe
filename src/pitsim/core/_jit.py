"""The one place where the compilation options of the core are chosen, and where numba keeps
what it compiled."""

import contextlib
import hashlib
import shutil
import tempfile
from pathlib import Path

import numba
from numba import njit, types

__all__ = [
    "CACHE_FOLDER",
    "COMPILE_RECORD",
    "JIT_OPTIONS",
    "core_njit",
    "inline_jit",
    "jit",
]

# error_model="numpy": a division by zero gives inf/NaN (which the run and the collision
# solve detect and report) instead of raising ZeroDivisionError deep inside the core
JIT_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}

_CORE = Path(__file__).resolve().parent


def _sources_stamp() -> str:
    """sha256 of every source file of the core (its path in the core and its bytes) and of
    numba's version: what every compiled function of the core may depend on."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_CORE.rglob("*.py")):
        digest.update(path.relative_to(_CORE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _cache_folders() -> tuple[Path, Path] | tuple[None, None]:
    """The folder of numba's cache of the core, named by the sources it was compiled from.

    numba keys a cached function on its own source file only: a caller whose file did not
    change keeps the compiled code of an edited callee (or record) in another file. So the
    core is cached in one folder per content of all its sources, ``pitsim-WHERE-WHAT`` (WHERE
    a hash of the core's path, WHAT of its sources and numba's version), inside the user's
    NUMBA_CACHE_DIR if set, else beside the sources (core/__pycache__) if writable, else in
    numba's cache folder of the user. The folders this install made for other sources are
    removed. Returns that folder and, beside it, the file in which pitsim's command line
    records how long the last compile took (pitsim-WHERE-compile-time.txt); None, None
    (numba's own choice) where the sources cannot be read."""
    try:
        stamp = _sources_stamp()
    except OSError:
        return None, None
    where = hashlib.sha256(str(_CORE).encode()).hexdigest()[:8]
    if numba.config.CACHE_DIR:
        base = Path(numba.config.CACHE_DIR)
    elif _writable(_CORE / "__pycache__"):
        base = _CORE / "__pycache__"
    else:
        from numba.misc.appdirs import AppDirs

        base = Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    for old in base.glob(f"pitsim-{where}-*"):
        if old.is_dir() and old.name != f"pitsim-{where}-{stamp}":
            shutil.rmtree(old, ignore_errors=True)
    for old in _CORE.glob("**/__pycache__/*.nb[ic]"):  # numba's own place, used before
        old.unlink(missing_ok=True)
    return base / f"pitsim-{where}-{stamp}", base / f"pitsim-{where}-compile-time.txt"


CACHE_FOLDER, COMPILE_RECORD = _cache_folders()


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
            return njit(**JIT_OPTIONS, **options)(function)

    return declare


def jit(function):
    """A compiled core function, compiled once per kind of its arguments.

    numba types a constant argument of a compiled caller (a table channel, a car index, a
    literal False) as a literal type and would compile a function of its own for each value:
    has_table seven times, the bicycle model's RK4 twice, each with everything it calls. Here
    a call from compiled code is typed with the constants' plain types (int64, bool), so each
    function compiles once per kind of argument (docs/design.md, Numerics)."""
    dispatcher = core_njit()(function)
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
