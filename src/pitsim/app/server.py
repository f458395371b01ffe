"""Serving the page: a local Bokeh server (through Panel), bound to 127.0.0.1 by default."""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

__all__ = ["DEFAULT_PORT", "LOCAL", "make_server", "serve", "warm_up"]

DEFAULT_PORT = 5006
LOCAL = ("127.0.0.1", "localhost", "::1")


def warm_up() -> subprocess.Popen | None:
    """Have the compiled core ready for the page's runs without making the page wait: loaded
    in a thread if numba's cache holds it, else compiled by a process of its own (on the other
    core; the page's runs are interpreted meanwhile, pitsim.core.interpret, and use the
    compiled core once it is cached). The process is stopped when the app ends; returns it."""
    from pitsim.core import interpret
    from pitsim.core import run as core_run
    from pitsim.simulation import simulate

    if interpret.compiled_ready(core_run.run_maneuver):
        threading.Thread(target=simulate, name="pitsim-load-core", daemon=True).start()
        return None
    child = subprocess.Popen(  # a session of its own: a Ctrl-C of the app does not reach it
        [sys.executable, "-c", "from pitsim import simulate; simulate()"],
        env={**os.environ, "PITSIM_CORE": "compiled"}, stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        preexec_fn=_end_with_parent)
    atexit.register(_stop, child)
    interpret.compile_elsewhere(child)  # the page's runs stay interpreted until it is done
    return child


def _end_with_parent() -> None:
    """In the child, before it runs: the kernel sends it SIGTERM when the app ends, however
    it ends (Linux's PR_SET_PDEATHSIG; elsewhere atexit stops it, on a clean exit)."""
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG


def _stop(child: subprocess.Popen) -> None:
    if child.poll() is None:
        child.terminate()
        try:
            child.wait(timeout=10)
        except subprocess.TimeoutExpired:
            child.kill()


def make_server(host: str = "127.0.0.1", port: int = DEFAULT_PORT, folder: Path | None = None):
    """The app's server, listening but not yet running; each browser session gets its own
    Explorer."""
    import panel as pn

    from pitsim.app.page import Explorer

    pn.extension("tabulator", notifications=False, console_output="disable",
                 design="native")

    def page():
        return Explorer(folder).layout

    if port == 0:  # any free port: the origins below must name the real one
        with socket.socket() as probe:
            probe.bind((host, 0))
            port = probe.getsockname()[1]
    # the websocket accepts pages served from here only (not another site open in a browser)
    origins = [f"{h}:{port}" for h in {"127.0.0.1", "localhost", host}]
    return pn.serve({"/": page}, port=port, address=host, show=False, start=False,
                    title="pitsim: PIT explorer", websocket_origin=origins, threaded=False,
                    print_url=False)


def serve(host: str = "127.0.0.1", port: int = DEFAULT_PORT, folder: Path | None = None,
          open_browser: bool = True, announce=print) -> None:
    """Run the app until Ctrl-C or SIGTERM (which stop the server cleanly and return)."""
    import signal

    for name in ("bokeh", "tornado"):
        logging.getLogger(name).setLevel(logging.WARNING)
    server = make_server(host, port, folder)  # a port in use fails before anything compiles
    warm_up()
    server.start()
    url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{server.port}/"
    announce(f"pitsim app: {url} (Ctrl-C stops it)")
    if open_browser:
        server.io_loop.add_callback(server.show, "/")

    def stop(*_):
        server.io_loop.asyncio_loop.call_soon_threadsafe(server.io_loop.stop)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        server.io_loop.start()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        server.stop()
