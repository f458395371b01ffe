"""The install of the README's two commands, timed in fresh virtual environments; writes the
install table of docs/performance.md and the line of the README.

    python3 benchmarks/bench_install.py                    # ~10-20 min: downloads everything
    python3 benchmarks/bench_install.py --write-doc --note "quiet machine"

Each step runs as a new user's machine would: a new venv from ``python3 -m venv``, pip with
no configuration file (``PIP_CONFIG_FILE=/dev/null``, no ``PIP_FIND_LINKS``: no local wheel
folder, index or constraints) and an empty pip cache (every wheel downloaded), then the same
again with the cache that the first pass filled (a second install on the same machine). The
steps:

1. command 1's pip upgrade, then ``pip install -e ".[app]"`` (what running and the app need);
2. command 2's ``pip install -e ".[test]"`` into that venv (the test tools);
3. for comparison, ``pip install -e ".[app]"`` with the pip that ``python3 -m venv`` brings
   (no upgrade).

Run it with the system's ``python3`` (it makes its own venvs); it needs the network.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance.md"
README = ROOT / "README.md"
BEGIN, END = "<!-- bench_install:begin -->", "<!-- bench_install:end -->"
README_BEGIN, README_END = "<!-- install times: begin -->", "<!-- install times: end -->"


def _fresh_environment() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_DISABLE_PIP_VERSION_CHECK="1")
    if "PIP_CERT" in os.environ:  # the machine's certificates, if pip needs them here
        env["PIP_CERT"] = os.environ["PIP_CERT"]
    return env


def timed(command: list[str], env: dict) -> float:
    """Wall time of a command [s]; fails loudly with its output."""
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
    took = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stdout[-3000:]}"
                           f"{done.stderr[-3000:]}")
    return took


def install_times(folder: Path) -> dict:
    """The three steps of the module docstring in new venvs under ``folder``, with pip's cache
    in ``folder/pip-cache`` (empty the first time) [s]."""
    env = _fresh_environment()
    env["PIP_CACHE_DIR"] = str(folder / "pip-cache")
    r = {}
    venv = folder / "venv"
    pip = [str(venv / "bin" / "pip"), "install", "-q"]
    r["venv"] = timed([sys.executable, "-m", "venv", str(venv)], env)
    r["pip"] = timed([*pip, "-U", "pip"], env)
    r["app"] = timed([*pip, "-e", ".[app]"], env)
    r["test"] = timed([*pip, "-e", ".[test]"], env)
    old = folder / "venv-bundled-pip"
    timed([sys.executable, "-m", "venv", str(old)], env)
    r["app_bundled_pip"] = timed([str(old / "bin" / "pip"), "install", "-q", "-e", ".[app]"],
                                 env)
    r["bundled_pip"] = subprocess.run([str(old / "bin" / "pip"), "--version"],
                                      capture_output=True, text=True).stdout.split()[1]
    r["new_pip"] = subprocess.run([str(venv / "bin" / "pip"), "--version"],
                                  capture_output=True, text=True).stdout.split()[1]
    shutil.rmtree(venv)
    shutil.rmtree(old)
    return r


def table(r: dict) -> str:
    cold, warm = r["cold"], r["warm"]
    one = cold["venv"] + cold["pip"] + cold["app"]
    lines = [
        f"Measured {r['date']} by `benchmarks/bench_install.py` on {r['machine']}"
        f"{'; ' + r['note'] if r['note'] else ''}: fresh venvs, pip without the machine's "
        "configuration; nothing downloaded before (no cache) / pip's cache of a first install.",
        "",
        "| step | no cache | with pip's cache |",
        "|---|---|---|",
        f"| `python3 -m venv .venv` | {cold['venv']:.0f} s | {warm['venv']:.0f} s |",
        f"| `pip install -U pip` (pip {cold['bundled_pip']} → {cold['new_pip']}) | "
        f"{cold['pip']:.0f} s | {warm['pip']:.0f} s |",
        f"| `pip install -e \".[app]\"` (command 1: running and the app) | {cold['app']:.0f} s | "
        f"{warm['app']:.0f} s |",
        f"| `pip install -e \".[test]\"` after it (command 2: the test tools) | "
        f"{cold['test']:.0f} s | {warm['test']:.0f} s |",
        f"| for comparison: `pip install -e \".[app]\"` with pip {cold['bundled_pip']} "
        f"(no upgrade) | {cold['app_bundled_pip']:.0f} s | {warm['app_bundled_pip']:.0f} s |",
        f"| **command 1's install** (venv, pip, `.[app]`) | **{one:.0f} s** | "
        f"{warm['venv'] + warm['pip'] + warm['app']:.0f} s |",
    ]
    return "\n".join(lines)


def readme_line(r: dict) -> str:
    cold = r["cold"]
    one = cold["venv"] + cold["pip"] + cold["app"]
    text = (f"Installing took {one:.0f} s for the first command and {cold['test']:.0f} s more "
            f"for the second, downloading everything ({r['date']}, {r['machine']}"
            f"{', ' + r['note'] if r['note'] else ''}; "
            "[docs/performance.md](docs/performance.md#installing)); the first run (nothing "
            "compiles: docs/performance.md, the first run) and the tests come on top.")
    return textwrap.fill(text, width=95, break_on_hyphens=False)


def _replace(path: Path, begin: str, end: str, text: str) -> None:
    content = path.read_text()
    head, rest = content.split(begin)
    _, tail = rest.split(end)
    path.write_text(f"{head}{begin}\n{text}\n{end}{tail}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-doc", action="store_true",
                        help="replace the install table of docs/performance.md and the "
                             "README's line")
    parser.add_argument("--note", default="", help="a remark for the table (e.g. the load)")
    args = parser.parse_args()
    sys.stdout.reconfigure(line_buffering=True)
    r = {"date": datetime.date.today().isoformat(), "note": args.note,
         "machine": f"{os.cpu_count()} cores ({platform.processor() or platform.machine()}), "
                    f"Python {platform.python_version()}"}
    with tempfile.TemporaryDirectory(prefix="pitsim-bench-install-") as tmp:
        r["cold"] = install_times(Path(tmp))
        print("no cache:", {k: round(v, 1) if isinstance(v, float) else v
                            for k, v in r["cold"].items()})
        r["warm"] = install_times(Path(tmp))
        print("with cache:", {k: round(v, 1) if isinstance(v, float) else v
                              for k, v in r["warm"].items()})
    text = table(r)
    print(text)
    print(readme_line(r))
    if args.write_doc:
        _replace(DOC, BEGIN, END, text)
        _replace(README, README_BEGIN, README_END, readme_line(r))
        print(f"wrote the table into {DOC} and the line into {README}")


if __name__ == "__main__":
    main()
