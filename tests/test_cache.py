"""numba's on-disk cache of the core (pitsim.core.cache): an edit of any core source is compiled
again, also in the functions of other files that call it."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

# a caller in core/vehicle.py whose callee, the slip angle, lives in core/tires.py
CALL = """
from pitsim.core import cache
from pitsim.core.tires import SLIP_BOUNDED
from pitsim.core.types import VehicleParams
from pitsim.core.vehicle import linear_axle_forces

params = VehicleParams(*[1.0] * len(VehicleParams._fields))
front, _ = linear_axle_forces(20.0, 0.5, 0.1, 0.02, params, SLIP_BOUNDED)
print(repr(front), linear_axle_forces.stats.cache_hits[linear_axle_forces.signatures[0]],
      getattr(cache, "CACHE_FOLDER", None))
"""
CALLEE_LINE = "    return -atan2(v_wheel, abs(u_wheel))\n"  # the slip angle with steering


def _call(package: Path, env: dict) -> tuple[float, int, Path]:
    """The caller's front axle force, whether it came from numba's cache, the cache folder:
    in a new process that imports pitsim from ``package``."""
    proc = subprocess.run([sys.executable, "-c", CALL], capture_output=True, text=True,
                          cwd=package, env={**env, "PYTHONPATH": str(package)}, timeout=300)
    assert proc.returncode == 0, proc.stderr
    force, hits, folder = proc.stdout.split()
    return float(force), int(hits), Path(folder)


@pytest.mark.parametrize("user_cache_dir", [False, True],
                         ids=["beside-the-sources", "NUMBA_CACHE_DIR"])
def test_an_edited_callee_in_another_file_changes_its_callers_result(tmp_path, user_cache_dir):
    """numba keys a cached function on its own file only; the core's cache is keyed on all
    its sources, so halving the slip angle in tires.py halves the force of vehicle.py's
    caller, which numba loaded from its cache before the edit (a stale cache gave a result
    of 23 instead of 33 metric columns once)."""
    package = tmp_path / "package"
    shutil.copytree(SRC / "pitsim", package / "pitsim",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if user_cache_dir:
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")
    first, hits, folder = _call(package, env)
    again, hits_again, same_folder = _call(package, env)
    assert (again, hits, hits_again, same_folder) == (first, 0, 1, folder)  # from the cache

    tires = package / "pitsim/core/tires.py"
    source = tires.read_text()
    assert source.count(CALLEE_LINE) == 1
    tires.write_text(source.replace(CALLEE_LINE, CALLEE_LINE.replace("-atan2", "-0.5 * atan2")))
    edited, hits_edited, new_folder = _call(package, env)

    assert edited == pytest.approx(0.5 * first, rel=1e-12) and hits_edited == 0
    base = tmp_path / "numba-cache" if user_cache_dir else package / "pitsim/core/__pycache__"
    assert folder.parent == base and new_folder.parent == base and new_folder != folder
    assert not folder.exists()  # the cache of the old sources is removed
    if user_cache_dir:
        assert not list((package / "pitsim").rglob("*.nb[ic]"))  # nothing beside the sources

def test_the_command_line_finds_the_cold_cache_in_the_cores_cache_folder():
    """pitsim run says that the core compiles when numba's index of the compiled run is not
    in the cache folder of the present sources; it records the compile time beside it."""
    from pitsim import cli
    from pitsim.core import cache

    index = cli._core_cache_index()
    assert cache.CACHE_FOLDER in index.parents
    assert cli._compile_record(index) == cache.COMPILE_RECORD
    assert cache.COMPILE_RECORD.parent == cache.CACHE_FOLDER.parent
