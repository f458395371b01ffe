"""Rewrite the printed output of the README's Python examples (tests/test_readme.py checks
them) after a change that moves results: python benchmarks/update_readme_examples.py

Runs `pitsim run` and the README's grid command in a temporary folder, as the test does,
executes every Python block that is followed by "prints", and puts what it printed there.
The quickstart table ("It prints") is `pitsim run`'s own output at 100 columns."""

import contextlib
import io
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PITSIM = [sys.executable, "-m", "pitsim"]
EXAMPLE = re.compile(r"(```python\n(.*?)```\n\nprints\n\n```\n)(.*?)(```)", re.S)


def main() -> None:
    text = README.read_text()
    env = {**os.environ, "COLUMNS": "100"}
    with tempfile.TemporaryDirectory() as folder:
        run = subprocess.run([*PITSIM, "run"], cwd=folder, capture_output=True, text=True,
                             env=env, check=True).stdout
        table = "\n".join(line.rstrip() for line in run.strip("\n").splitlines()
                          if "compiling the core" not in line)
        text = re.sub(r"(It prints\n\n```\n)(.*?)(```)",
                      lambda m: m.group(1) + table.replace(str(folder), "pitsim-out") + "\n"
                      + m.group(3), text, count=1, flags=re.S)
        command = re.search(r"`\.venv/bin/pitsim (study grid --vary[^`]*)`", text).group(1)
        subprocess.run([*PITSIM, *command.split(), "--quiet"], cwd=folder, check=True,
                       env=env)
        here = os.getcwd()
        os.chdir(folder)

        def printed(match):
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(match.group(2), "README example", "exec"), {})
            shown = "\n".join(line.rstrip() for line in out.getvalue().strip("\n").splitlines())
            return match.group(1) + shown + "\n" + match.group(4)

        try:
            text = EXAMPLE.sub(printed, text)
        finally:
            os.chdir(here)
    README.write_text(text)
    print(f"rewrote the printed output in {README}")


if __name__ == "__main__":
    main()
