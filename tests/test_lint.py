"""The lint gate: ruff (configured in ruff.toml) finds nothing, `duplicates` nothing but setup.py, and the core
library has no import cycle."""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "src" / "b2p2_core"


def test_ruff_finds_nothing() -> None:
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise", "."],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, f"ruff check (fix with ./b2p2 lint --fix or by hand):\n{run.stdout}{run.stderr}"


def test_duplicates_finds_nothing_but_the_setup_py_boilerplate() -> None:
    """The tool library's ``duplicates`` (on this machine's PATH): no repeated code but the
    five packages' setup.py, which colcon needs one per package."""
    tool = shutil.which("duplicates")
    if tool is None:
        pytest.skip("the duplicates command is not on this machine's PATH")
    run = subprocess.run([tool, "--most", "200", "--seconds", "120"], cwd=ROOT, capture_output=True, text=True,
                         timeout=180)
    lines = run.stdout.splitlines()
    assert not [line for line in lines if line.startswith("incomplete:")], run.stdout
    rows = [line for line in lines if re.match(r"D\d+ ", line)]
    places = [re.findall(r"(\S+):\d+-\d+", row) for row in rows]
    assert places == [p for p in places if all(Path(f).name == "setup.py" for f in p)] and rows, \
        "repeated code (./b2p2 lint does not fix it; `duplicates` lists it):\n" + "\n".join(
            row for row, p in zip(rows, places) if not all(Path(f).name == "setup.py" for f in p))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(CORE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` but those under ``if TYPE_CHECKING:`` (never imported at run time)."""
    for child in ast.iter_child_nodes(tree):
        if isinstance(child, ast.If) and isinstance(child.test, ast.Name) and child.test.id == "TYPE_CHECKING":
            branches = child.orelse
        else:
            branches = [child]
        for node in branches:
            yield node
            yield from _runtime_nodes(node)


def _imports(path: Path, name: str, modules: set[str]) -> set[str]:
    """b2p2_core modules that ``path`` imports at run time, at module level or in a function."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in _runtime_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package, one level up per dot after the first
                parent = package.rsplit(".", node.level - 1)[0]
                base = f"{parent}.{base}" if base else parent
            for a in node.names:  # `from pkg import mod` depends on pkg.mod, `from mod import f` on mod
                found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
    # a module's own packages are initialised before it anyway: not a dependency of its own
    return {m for m in found if m in modules and m != name and not name.startswith(m + ".")}


def test_core_library_has_no_import_cycle() -> None:
    files = {_module_name(p): p for p in CORE.rglob("*.py")}
    modules = set(files)
    graph = {name: _imports(path, name, modules) for name, path in files.items()}
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state and (cycle := visit(n)):
                return cycle
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)):
            raise AssertionError("import cycle: " + " -> ".join(cycle))
