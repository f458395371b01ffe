"""The one place where the compilation options of the core are chosen."""

from numba import njit

# error_model="numpy": a division by zero gives inf/NaN (which the engine and the collision
# solve detect and report) instead of raising ZeroDivisionError deep inside the core
JIT_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}
jit = njit(**JIT_OPTIONS)
# small helpers of the integrator's inner loop that take the input tables (arrays): inlined
inline_jit = njit(inline="always", **JIT_OPTIONS)
