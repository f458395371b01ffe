"""The one place where the compilation options of the core are chosen."""

from numba import njit

jit = njit(cache=True, nogil=True)
