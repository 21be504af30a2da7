"""``pip wheel .`` gives a wheel whose native core works in a fresh venv with only its
dependencies (from PyPI): built by the package's build backend, nothing from this tree or
its .venv. Slow (1-3 min: a fresh venv, the build requirements, the C++ build)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import venv

from support import REPO

SKIP = {".git", ".venv", "build", "out", "runs", "__pycache__", ".pytest_cache",
        ".hypothesis", ".ruff_cache", ".mypy_cache", "notebooks", "data"}

_CHECK = """
import ompl_social._native as nat          # before ompl: found through the rpath
import ompl_social
from ompl_social.objectives.backend import native_module, resolve_backend
from ompl_social.planning import PlanningScene, plan_path
assert native_module() is nat and nat.ompl_types_visible()
assert resolve_backend(None) == "native"
sc = ompl_social.load_scenario("default")
an = ompl_social.analyse_scene(sc)
scene = PlanningScene.from_analysis(an, target=1)
r = [plan_path(scene, sc.robot_pose[:2], None, time=30.0, seed=2, iterations=400,
               backend=b) for b in ("native", "python")]
assert (r[0].path == r[1].path).all() and r[0].status.exact
print("native", ompl_social.__file__, round(r[0].cost, 6))
"""


def _ignore(_dir, names):
    return [n for n in names if n in SKIP or n.endswith((".so", ".egg-info"))]


def test_a_wheel_built_by_pip_works_in_a_fresh_venv(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=_ignore)
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = str(env_dir / "bin" / "python")
    wheels = tmp_path / "wheels"
    build = subprocess.run([py, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w",
                            str(wheels), str(src)], capture_output=True, text=True,
                           timeout=1200)
    assert build.returncode == 0, build.stderr[-3000:]
    (whl,) = wheels.glob("ompl_social-*.whl")
    assert "linux" in whl.name or "macos" in whl.name  # a platform wheel: it holds the .so
    inst = subprocess.run([py, "-m", "pip", "install", "--quiet", str(whl)],
                          capture_output=True, text=True, timeout=1200)
    assert inst.returncode == 0, inst.stderr[-3000:]
    run = subprocess.run([py, "-c", _CHECK], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.startswith("native " + str(env_dir)), run.stdout
    assert "leaked" not in run.stderr and "native core unavailable" not in run.stderr
    assert sys.executable != py
