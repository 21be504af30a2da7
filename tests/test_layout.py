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


def _imported_modules(path: Path) -> set[str]:
    """Every ``ompl_social`` module ``path`` imports, wherever the import stands: at the top,
    inside a function, or under ``if TYPE_CHECKING:`` (a type-only import is a dependency
    too). Relative imports are resolved against the file's installed package."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package
                for _ in range(node.level - 1):
                    up = up.rpartition(".")[0]
                base = f"{up}.{base}" if base else up
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)
    return {n for n in names if n.startswith("ompl_social.")}


def _imported_stages(path: Path) -> set[str]:
    return {n.split(".")[1] for n in _imported_modules(path) if n.split(".")[1] in ORDER}


def _module_name(path: Path) -> str:
    """The installed name of a source file (``hardware/bridge.py``:
    ``ompl_social.hardware.bridge``)."""
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    if parts[0] != "ompl_social":
        parts.insert(0, "ompl_social")
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _all_modules() -> dict[str, Path]:
    files = sorted((REPO / "ompl_social").rglob("*.py"))
    files += sorted((REPO / "objectives").rglob("*.py")) + sorted((REPO / "hardware").rglob("*.py"))
    return {_module_name(p): p for p in files}


def _import_graph() -> dict[str, set[str]]:
    """Module -> the modules of ours it imports (a name imported from a package that is not
    a submodule counts as the package)."""
    mods = _all_modules()
    graph = {}
    for name, path in mods.items():
        graph[name] = {m for m in _imported_modules(path) if m in mods and m != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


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


def test_the_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles_counting_type_only_and_function_level_imports():
    graph = _import_graph()
    assert len(graph) > 60
    assert "ompl_social.planning.free_space" in graph["ompl_social.planning.planning_scene"]
    assert _cycles(graph) == []


def _defined_names(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                elts = t.elts if isinstance(t, ast.Tuple) else [t]
                names.update(e.id for e in elts if isinstance(e, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def _exports(tree: ast.Module) -> list[str] | None:
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and getattr(node.targets[0], "id", "") == "__all__"):
            return [ast.literal_eval(e) for e in node.value.elts]  # type: ignore[attr-defined]
    return None


def test_every_public_name_has_one_home():
    """A module's ``__all__`` lists only what it defines; only a package's ``__init__``
    re-exports, and only names whose home is inside that package."""
    homes: dict[str, list[str]] = {}
    inits: dict[str, list[str]] = {}
    problems = []
    for name, path in _all_modules().items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        exported = _exports(tree)
        if exported is None:
            continue
        if path.name == "__init__.py":
            inits[name] = [n for n in exported if n not in _defined_names(tree)]
            exported = [n for n in exported if n in _defined_names(tree)]
        else:
            stray = sorted(set(exported) - _defined_names(tree))
            if stray:
                problems.append(f"{path.relative_to(REPO)} exports names it does not define: "
                                f"{stray}")
        for n in exported:
            homes.setdefault(n, []).append(name)
    problems += [f"{n} is defined and exported in {mods}" for n, mods in homes.items()
                 if len(mods) > 1]
    for package, names in inits.items():
        outside = sorted(n for n in names
                         if n not in homes or not homes[n][0].startswith(package + "."))
        if outside:
            problems.append(f"{package} re-exports names from outside the package: {outside}")
    assert len(homes) > 300
    assert not problems, "\n".join(problems)
