import os
import signal
import threading

import pytest
from hypothesis import HealthCheck, settings

from pitsim.config import load_vehicle

# The first call of a compiled function compiles it: no per-example deadline.
# In CI the examples are fixed (derandomize) so that a run is reproducible; locally they vary.
settings.register_profile("pitsim", deadline=None, max_examples=60,
                          derandomize=bool(os.environ.get("CI")),
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("pitsim")


@pytest.fixture(scope="session", autouse=True)
def _ctrl_c_reaches_the_tests():
    """A suite started as a background job (`pytest &` from a script) inherits SIGINT
    ignored, and so do the commands its tests start: the tests of what a Ctrl-C does would
    fail for the way the suite was started. Python's own handler is put back (a child
    process then gets the default, as from a terminal)."""
    if threading.current_thread() is threading.main_thread() \
            and signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def sedan():
    """The big sedan of Table 1 (pitsim.config.Vehicle)."""
    return load_vehicle("big_sedan")


@pytest.fixture(scope="session")
def sedan_params(sedan):
    return sedan.params()


@pytest.fixture(scope="session")
def planar_params(sedan):
    """The big sedan with roll decoupled (h = 0, I_xz = 0): a planar rigid body."""
    return sedan.params()._replace(roll_arm=0.0, product_inertia=0.0)


def pytest_collection_modifyitems(config, items):
    """The suite runs on every core (pytest-xdist, addopts ``-n auto --dist loadgroup``):
    the tests that use a module's fixture of module scope run on one worker, so that it is
    made once (a study, a local cluster, a running app or S3 server: 5-40 s each), not once
    on each worker. The other tests go to whichever worker is free."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        shared = sorted(name for name, defs in info.name2fixturedefs.items()
                        if defs[-1].scope == "module")
        if shared:
            item.add_marker(pytest.mark.xdist_group(f"{item.module.__name__}:{shared[0]}"))
