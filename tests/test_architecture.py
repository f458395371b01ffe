"""Layering and style are part of the contract: the layers of pyproject.toml and no import
circle (import-linter), ruff clean, every output written atomically, no module uses another's
private names, each module outside the core declares ``__all__``."""

import ast
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def tool(name):
    """A tool of the environment the tests run in: the folder of ``sys.executable`` first, then
    that interpreter's scripts folder, never PATH (another Python's ``lint-imports`` cannot
    see pitsim: "Could not find package 'pitsim' in your Python path")."""
    for folder in (Path(sys.executable).parent, Path(sysconfig.get_path("scripts"))):
        for path in (folder / name, folder / f"{name}.exe"):
            if path.is_file():
                return str(path)
    pytest.fail(f"{name} is not installed beside {sys.executable}: pip install -e '.[test]'")


@pytest.fixture
def foreign_tools_first_on_path(tmp_path, monkeypatch):
    """A ``lint-imports`` and a ``ruff`` that fail, first on PATH: the tests must not use them."""
    for name in ("lint-imports", "ruff"):
        script = tmp_path / name
        script.write_text("#!/bin/sh\necho 'a foreign tool from PATH' >&2\nexit 3\n")
        script.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ.get('PATH', '')}")
    assert shutil.which("ruff") == str(tmp_path / "ruff")
    return tmp_path


CONTRACTS = ("Layers: cli > app > api > studies", "Studies: paper, the small studies, reconstruct",
             "Reconstruct: run > report > sampler", "No import circle",
             "The compiled core imports no library of the boundary")


def test_the_layers_hold_and_no_import_circle(foreign_tools_first_on_path):
    """The import-linter contracts of pyproject.toml: every module imports only the layers
    below its own (the core none of the outer ones), the studies are layered too, and no
    package has an import circle at any depth (function-level imports count). It runs the
    venv's lint-imports although a failing one comes first on PATH."""
    proc = subprocess.run([tool("lint-imports"), "--no-cache"], cwd=ROOT, capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    text = " ".join(proc.stdout.split())  # lines wrapped by the terminal width
    for name in CONTRACTS:
        assert name in text, name
    assert f"Contracts: {len(CONTRACTS)} kept, 0 broken." in text


def test_ruff_clean(foreign_tools_first_on_path):
    """ruff check . (the venv's ruff, a failing one first on PATH)."""
    proc = subprocess.run([tool("ruff"), "check", "."], cwd=ROOT, capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stdout


# Calls that write a file. Every output file is written through pitsim.tables.write_atomic
# (a temporary file beside it, renamed into place: docs/design.md), so each such call must
# sit inside a function or lambda given to write_atomic, whose argument is the temporary file.
WRITING_CALLS = {"savefig", "save", "write_text", "write_bytes", "to_csv", "to_parquet",
                 "to_netcdf", "to_zarr", "dump", "imwrite"}
# The writes that are not of an output file, each with its reason
NOT_OUTPUT_FILES = {
    # the grid's log of finished cases: appended a line per case, a torn last line ignored
    ("studies/grid.py", "open"),
    # a loaded scenario file, validated through a temporary folder that is then removed
    ("app/page.py", "write_text"),
    # a Zarr store is a folder (write_atomic is for files): written beside, then renamed
    ("studies/grid.py", "to_zarr"),
    # a table too long to hold (tables.TableAppender): it grows batch by batch beside its
    # name, in NAME.partial, renamed into place when it ends
    ("tables.py", "open"),
    ("tables.py", "to_csv"),
}


def _writes(tree):
    """(call name, line, whether it is inside a writer given to write_atomic) of every
    file-writing call of a module."""
    parents = {}
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            parents[child] = node
    writers = set()  # the functions and lambdas passed to write_atomic (by name or inline)
    local = {n.name: n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(
                node.func, "attr", None)) == "write_atomic":
            for arg in node.args[1:]:
                writers.add(local.get(getattr(arg, "id", None), arg))
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = getattr(node.func, "attr", getattr(node.func, "id", None))
        mode = next((a.value for a in node.args[:1] + [k.value for k in node.keywords
                                                          if k.arg == "mode"]
                     if isinstance(a, ast.Constant) and isinstance(a.value, str)), "")
        if name not in WRITING_CALLS and not (name == "open" and set(mode) & set("wax")):
            continue
        inside, parent = False, parents.get(node)
        while parent is not None and not inside:
            inside = parent in writers
            parent = parents.get(parent)
        found.append((name, node.lineno, inside))
    return found


def test_every_output_file_is_written_atomically():
    package = ROOT / "src" / "pitsim"
    direct = []
    for path in sorted(package.rglob("*.py")):
        module = path.relative_to(package).as_posix()
        for name, line, inside in _writes(ast.parse(path.read_text())):
            if not inside and (module, name) not in NOT_OUTPUT_FILES:
                direct.append(f"{module}:{line}: {name}(...)")
    assert not direct, "written without write_atomic: " + ", ".join(direct)
    # the scan finds what it looks for: a direct write in a module is reported
    sample = ast.parse("def f(fig, p):\n    fig.savefig(p)\n    write_atomic(p, lambda t: "
                       "fig.savefig(t))\n")
    assert [(n, inside) for n, _, inside in _writes(sample)] == [("savefig", False),
                                                                ("savefig", True)]


# --- private names stay in their module --------------------------------------------------
# A name with one leading underscore belongs to its module: another module that needs it
# needs a public name (pitsim.config.unit_of, pitsim.plots.outline_at). A private module
# (pitsim.core._jit) belongs to its package.
PACKAGE = ROOT / "src" / "pitsim"


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _is_module(dotted: str) -> bool:
    base = PACKAGE.parent.joinpath(*dotted.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _dotted(node) -> str | None:
    """``a.b.c`` of a chain of attributes on a name (None for anything else)."""
    names = []
    while isinstance(node, ast.Attribute):
        names.append(node.attr)
        node = node.value
    return ".".join([node.id, *reversed(names)]) if isinstance(node, ast.Name) else None


def private_crossings(tree, module: str, is_package: bool = False) -> list[str]:
    """What ``module`` (its syntax tree) uses of the private names of other pitsim modules:
    ``from pitsim.x import _y`` (also relative, also ``as`` another name), ``m._y`` and
    ``getattr(m, "_y")`` on a pitsim module bound by any import (``import pitsim.x as m``,
    ``from pitsim import x``, ``importlib.import_module("pitsim.x")``), and a private module
    imported from outside its package."""
    found = []
    bound = {}  # local name -> the pitsim module it is bound to

    def outside_package(dotted):  # a private module (pitsim.core._jit) seen from outside
        parts = dotted.split(".")
        return any(_private(part) and not (module + ".").startswith(".".join(parts[:i]) + ".")
                   for i, part in enumerate(parts))

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            source = node.module or ""
            if node.level:  # relative: from the module's own package up
                up = module.split(".")[:len(module.split(".")) - node.level + is_package]
                source = ".".join(up + ([node.module] if node.module else []))
            if source.split(".")[0] != "pitsim":
                continue
            if outside_package(source):
                found.append(f"from {source} import ...")
            for alias in node.names:
                target = f"{source}.{alias.name}"
                if _is_module(target):
                    bound[alias.asname or alias.name] = target
                    if outside_package(target):
                        found.append(f"from {source} import {alias.name}")
                elif _private(alias.name) and source != module:
                    found.append(f"from {source} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "pitsim":
                    if outside_package(alias.name):
                        found.append(f"import {alias.name}")
                    bound[alias.asname or "pitsim"] = alias.name if alias.asname else "pitsim"
        elif (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
              and _dotted(node.value.func) in ("importlib.import_module", "import_module",
                                               "__import__")
              and node.value.args and isinstance(node.value.args[0], ast.Constant)):
            for target in node.targets:
                if isinstance(target, ast.Name):
                    bound[target.id] = str(node.value.args[0].value)
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            owner, name = _dotted(node.value), node.attr
        elif (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "getattr"
              and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)
              and isinstance(node.args[1].value, str) and _private(node.args[1].value)):
            owner, name = _dotted(node.args[0]), node.args[1].value
        else:
            continue
        head, _, rest = (owner or "").partition(".")
        if head in bound:
            target = bound[head] + (f".{rest}" if rest else "")
            if _is_module(target) and target != module:
                found.append(f"{target}.{name}")
    return found


def test_no_module_uses_the_private_names_of_another():
    crossings = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for text in private_crossings(tree, _module_name(path), path.name == "__init__.py"):
            crossings.add((path.relative_to(PACKAGE).as_posix(), text))
    assert not crossings, "private names used across modules (make them public): " + ", ".join(
        f"{module}: {text}" for module, text in sorted(crossings))


def test_the_private_name_scan_finds_each_way_in():
    sample = ast.parse(
        "import importlib\n"
        "import pitsim.simulation as sim\n"
        "import pitsim.studies.montecarlo\n"
        "from pitsim import plots\n"
        "from pitsim.app import views as v\n"
        "from pitsim.config import _unit_of\n"
        "from pitsim.config import _bounds_text as bounds_text\n"
        "from . import _local\n"
        "from .live import _lean\n"
        "from pitsim.core._jit import jit\n"
        "units = importlib.import_module('pitsim.units')\n"
        "plots._outline(1)\n"
        "v._small({})\n"
        "sim._cached_vehicle('big_sedan', 'vehicle')\n"
        "pitsim.studies.montecarlo._input_factor('speed')\n"
        "getattr(plots, '_outline')\n"
        "units._registry\n"
        # not crossings: a dunder, a public name, an object's attribute, the module's own
        "plots.__name__, plots.outline_at, v.RunView._fields, self._view, _own()\n")
    assert sorted(private_crossings(sample, "pitsim.app.page")) == sorted([
        "from pitsim.config import _unit_of",
        "from pitsim.config import _bounds_text",
        "from pitsim.app import _local",
        "from pitsim.app.live import _lean",
        "from pitsim.core._jit import ...",
        "pitsim.plots._outline",
        "pitsim.app.views._small",
        "pitsim.simulation._cached_vehicle",
        "pitsim.studies.montecarlo._input_factor",
        "pitsim.plots._outline",
        "pitsim.units._registry",
    ])
    # a private module inside its own package, and a module's own private names, are its own
    inside = ast.parse("from pitsim.core._jit import jit\nfrom pitsim.core.vehicle import _x\n")
    assert private_crossings(inside, "pitsim.core.tires") == [
        "from pitsim.core.vehicle import _x"]
    assert private_crossings(ast.parse("from pitsim.plots import _y\n"), "pitsim.plots") == []


# --- each module outside the core declares its public names ---------------------------------


def _top_level_names(tree) -> set[str]:
    """The names a module binds at its top level (also inside top-level if/try blocks)."""
    names = set()
    statements = list(tree.body)
    while statements:
        node = statements.pop()
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.If | ast.Try):
            statements += node.body + node.orelse + getattr(node, "finalbody", []) + [
                s for handler in getattr(node, "handlers", []) for s in handler.body]
    return names


def declared_all(tree) -> list[str] | None:
    """The names of a module's ``__all__`` if it is a literal list or tuple, [] if it is
    computed (as pitsim/__init__.py's, from its stub), None if there is none."""
    for node in tree.body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        for target in targets:
            names = {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
            if "__all__" in names:
                if isinstance(target, ast.Name) and isinstance(node.value, ast.List | ast.Tuple):
                    return [ast.literal_eval(e) for e in node.value.elts]
                return []
    return None


def test_every_module_outside_the_core_declares_what_it_exports():
    missing, unbound = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        module = path.relative_to(PACKAGE).as_posix()
        if module.startswith("core/"):
            continue
        tree = ast.parse(path.read_text())
        names = declared_all(tree)
        if names is None:
            missing.append(module)
            continue
        assert len(set(names)) == len(names), f"{module}: a name twice in __all__"
        defined = _top_level_names(tree)
        unbound += [f"{module}: {name}" for name in names if name not in defined]
    assert not missing, "no __all__: " + ", ".join(missing)
    assert not unbound, "in __all__ but not defined: " + ", ".join(unbound)
    # the check reads what it must: a literal list, a name it lacks
    sample = ast.parse("import os\nif os:\n    A = 1\ndef f(): pass\n__all__ = ['A', 'f', 'g']\n")
    assert declared_all(sample) == ["A", "f", "g"]
    assert declared_all(ast.parse("__all__: list[str] = []\n")) == []
    assert declared_all(ast.parse("A = 1\n")) is None
    assert _top_level_names(sample) == {"os", "A", "f", "__all__"}
