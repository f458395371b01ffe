"""The README's printed output is current: its quickstart table is what `pitsim run` prints,
and every Python block followed by "prints" prints exactly that."""

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
PITSIM = [sys.executable, "-m", "pitsim"]
COMPILING = "compiling the core"  # printed only while numba's cache is cold


def lines(text: str) -> list[str]:
    return [line.rstrip() for line in text.strip("\n").splitlines()]


def python_examples() -> list[tuple[str, str]]:
    """(code, printed) of every README Python block followed by its output."""
    return re.findall(r"```python\n(.*?)```\n\nprints\n\n```\n(.*?)```", README, re.S)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder where the README's `pitsim run` and grid command have run."""
    folder = tmp_path_factory.mktemp("readme")
    env = {**os.environ, "COLUMNS": "100"}
    run = subprocess.run([*PITSIM, "run"], cwd=folder, capture_output=True, text=True,
                         env=env, check=True)
    command = re.search(r"`\.venv/bin/pitsim (study grid --vary[^`]*)`", README).group(1)
    subprocess.run([*PITSIM, *command.split(), "--quiet"], cwd=folder, check=True, env=env)
    return folder, run.stdout


def test_quickstart_table_is_what_pitsim_run_prints(workdir):
    _, printed = workdir
    shown = re.search(r"It prints\n\n```\n(.*?)```", README, re.S).group(1)
    assert [line for line in lines(printed) if COMPILING not in line] == lines(shown)


def test_readme_has_the_python_examples():
    codes = [code for code, _ in python_examples()]
    assert len(codes) == 3
    assert "to_dataframe()" in codes[0] and "open_study(" in codes[1]
    assert 'Scenario(**summary["scenario"])' in codes[2]


@pytest.mark.parametrize("number", range(3))
def test_python_example_prints_what_the_readme_says(workdir, number, monkeypatch):
    folder, _ = workdir
    code, shown = python_examples()[number]
    monkeypatch.chdir(folder)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, f"README example {number + 1}", "exec"), {})
    assert lines(out.getvalue()) == lines(shown)


def test_every_default_output_folder_is_ignored_by_git():
    import typer.main

    from pitsim.cli import app

    ignored = (ROOT / ".gitignore").read_text().splitlines()
    command = typer.main.get_command(app)
    found = []

    def visit(group):
        for sub in group.commands.values():
            if hasattr(sub, "commands"):
                visit(sub)
                continue
            for param in sub.params:
                if param.name == "out" and param.default is not None:
                    found.append(str(param.default))

    visit(command)
    assert {"pitsim-out", "pitsim-study", "pitsim-mc", "pitsim-drivetrain"} <= set(found)
    for folder in found:
        assert f"/{folder}/" in ignored, folder
