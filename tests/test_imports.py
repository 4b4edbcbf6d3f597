"""The modules import one way: asymq's import graph (imports inside functions included) has no
cycle, and the light modules the campaign runner and the launchers load at the top stay free of
torch."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("asymq", "hydra_plugins")


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, known: set[str]) -> set[str]:
    """The asymq modules ``path`` imports anywhere in its body (``from asymq import x`` names the
    module asymq.x where there is one)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return {m for m in found if m in known}


def graph() -> dict[str, set[str]]:
    files = [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]
    known = {module_name(p) for p in files}
    return {module_name(p): imports_of(p, known) - {module_name(p), "asymq"} for p in files}


def test_the_import_graph_has_no_cycle():
    edges, path, done = graph(), [], set()

    def visit(m: str) -> None:
        if m in path:
            cycle = path[path.index(m) :] + [m]
            pytest.fail("import cycle: " + " → ".join(cycle))
        if m in done:
            return
        path.append(m)
        for n in sorted(edges[m]):
            visit(n)
        path.pop()
        done.add(m)

    for m in sorted(edges):
        visit(m)


def test_entry_points_are_imported_by_no_module_below_them():
    edges = graph()
    for entry in ("asymq.train", "asymq.play", "asymq.__main__"):
        users = sorted(m for m, deps in edges.items() if entry in deps and m not in ("asymq", "asymq.__main__"))
        allowed = {"hydra_plugins.asymq_plugins.packed_launcher"} if entry == "asymq.train" else set()
        assert set(users) <= allowed, f"{entry} is imported by {users}"


@pytest.mark.parametrize(
    "module",
    [
        "asymq.rundir",
        "asymq.campaign",
        "asymq.config",
        "asymq.machine",
        "asymq.recorder",
        "asymq.checkpoint",
        "hydra_plugins.asymq_plugins.packed_launcher",
    ],
)
def test_light_modules_import_no_torch(module):
    code = f"import sys, {module}; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0, f"{module} imports torch"
