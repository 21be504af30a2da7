"""The layout by pipeline stage holds: imports point one way, modules stay small, and
``import ompl_social`` stays light."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: each stage may import only the stages before it (and ``errors``)
ORDER = ["model", "scene", "objectives", "planning", "cruising", "experiments", "viz",
         "ros2", "hardware", "cli"]
FOLDER = {"objectives": REPO / "objectives", "hardware": REPO / "hardware"}


def _stage_files(stage: str) -> list[Path]:
    folder = FOLDER.get(stage, REPO / "ompl_social" / stage)
    return sorted(folder.rglob("*.py"))


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node except those under ``if TYPE_CHECKING:`` (annotations only)."""
    out, todo = [], [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))
    return out


def _imported_stages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return {n.split(".")[1] for n in names
            if n.startswith("ompl_social.") and n.split(".")[1] in ORDER}


@pytest.mark.parametrize("stage", ORDER)
def test_imports_point_down_the_pipeline(stage):
    allowed = set(ORDER[: ORDER.index(stage) + 1])
    if stage == "experiments":
        allowed.discard("viz")
    bad = {str(p.relative_to(REPO)): sorted(_imported_stages(p) - allowed)
           for p in _stage_files(stage) if _imported_stages(p) - allowed}
    assert not bad, f"{stage} imports later stages: {bad}"


def test_the_stages_exist_and_have_modules():
    for stage in ORDER:
        assert len(_stage_files(stage)) >= 2, stage


def test_no_module_is_too_big_to_hold_in_ones_head():
    files = [p for stage in ORDER for p in _stage_files(stage)]
    files += sorted((REPO / "ompl_social").glob("*.py"))
    sizes = {str(p.relative_to(REPO)): len(p.read_text(encoding="utf-8").splitlines())
             for p in files}
    assert len(sizes) > 40
    big = {name: n for name, n in sizes.items() if n > 550}
    assert not big, big


def test_importing_the_package_loads_no_heavy_stack():
    code = ("import sys, ompl_social; "
            "print(sorted(m for m in ('ompl', 'ortools', 'matplotlib', 'pymavlink') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout.strip()
    assert out == "[]"
