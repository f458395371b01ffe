"""Where numba keeps the compiled core: one folder per content of all the core's sources."""

import hashlib
import shutil
import tempfile
from pathlib import Path

import numba

__all__ = ["CACHE_FOLDER", "COMPILE_RECORD", "NOT_COMPILED"]

_CORE = Path(__file__).resolve().parent
# the core's modules that declare no compiled function: an edit of them compiles nothing again
NOT_COMPILED = ("cache.py", "interpret.py")


def _sources_stamp() -> str:
    """sha256 of every source file of the core but NOT_COMPILED (its path in the core and its
    bytes) and of numba's version: what every compiled function of the core may depend on."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_CORE.rglob("*.py")):
        if path.name in NOT_COMPILED:
            continue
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
