"""The README's examples run as written, and its group-detection numbers are measured."""

from __future__ import annotations

import itertools
import re
import subprocess
import sys

from support import DATA, REPO

from ompl_social.experiments.calibration import DETECTORS, predict_frames
from ompl_social.experiments.evaluation import (
    estimate_velocities,
    frame_times,
    read_frames,
    score_frames,
)
from ompl_social.model.grouping import cluster_groups
from ompl_social.model.params import SocialParams


def python_blocks() -> list[str]:
    text = (REPO / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_opens_with_the_two_setup_commands():
    text = (REPO / "README.md").read_text()
    first = re.search(r"```sh\n(.*?)```", text, flags=re.S).group(1).splitlines()
    assert [line.split()[:2] for line in first] == [["make", "demo"], ["make", "test"]]


def test_readme_python_examples_run_without_leak_reports(tmp_path):
    blocks = python_blocks()
    assert len(blocks) >= 2
    for i, code in enumerate(blocks):
        script = tmp_path / f"block{i}.py"
        script.write_text(code)
        r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                           cwd=tmp_path, timeout=300)
        assert r.returncode == 0, f"README block {i} failed:\n{r.stderr[-2000:]}"
        assert "leaked" not in r.stderr
        assert "Traceback" not in r.stderr


# --- the README's group-detection numbers are what the code measures -------------------

FRAME_TIME = {"cocktail_party.csv": 1e-6, "eth_ucy_zara01.csv": 0.04,
              "eth_ucy_seq_hotel.csv": 0.04}  # seconds per unit of the frame column


def table_after(heading: str) -> list[list[str]]:
    """Cells of the first markdown table under the README heading ``## heading``."""
    text = (REPO / "README.md").read_text()
    lines = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("|"))
    table = list(itertools.takewhile(lambda ln: ln.startswith("|"), lines[start:]))
    rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in table]
    return [r for r in rows if not set("".join(r)) <= set("-")]  # drop the |---| line


def test_readme_commands_name_files_in_data():
    text = (REPO / "README.md").read_text()
    named = set(re.findall(r"\bdata/([\w.]+\.csv)", text))
    assert named == set(FRAME_TIME)
    assert all((DATA / name).is_file() for name in named)


def test_threshold_table_is_measured():
    rows = table_after("Choosing the clustering threshold")
    header, t23, t1 = rows[0], rows[1], rows[2]
    assert header[0] == "a_thres" and t23[0] == "F1 (T = 2/3)" and t1[0] == "F1 (T = 1)"
    frames, _, _ = read_frames(DATA / "cocktail_party.csv")
    truth = [f.groups for f in frames]
    for k, thr in enumerate(header[1:], 1):
        p = SocialParams(a_thres=float(thr))
        pred = [cluster_groups(f.poses, p, method="paper") for f in frames]
        assert f"{score_frames(truth, pred, 2 / 3).f1:.3f}" == t23[k], f"a_thres {thr}"
        assert f"{score_frames(truth, pred, 1.0).f1:.3f}" == t1[k], f"a_thres {thr}"


def test_groups_table_is_measured():
    rows = table_after("Groups on real recordings")
    assert rows[0][:2] == ["file", "method"]
    assert {r[0] for r in rows[1:]} == set(FRAME_TIME)
    for name, how, gcff, micro, gcff_exact in rows[1:]:
        frames, _, _ = read_frames(DATA / name)
        if "from frames" in how:
            frames = estimate_velocities(frames, FRAME_TIME[name])
        thr = re.search(r"a_thres \(([\d.]+)\)", how)
        p = SocialParams(a_thres=float(thr.group(1))) if thr else SocialParams()
        method = how.split()[0].rstrip(",")
        assert method in DETECTORS, how
        # as `groups` does: frame times inferred from the file's vx, vy when it has them
        inferred = frames[0].velocities is not None and "from frames" not in how
        times = frame_times(frames, None if inferred else FRAME_TIME[name])
        pred = predict_frames(frames, p, method, times)
        truth = [f.groups for f in frames]
        s, exact = score_frames(truth, pred, 2 / 3), score_frames(truth, pred, 1.0)
        measured = [f"{s.f1:.3f}", f"{s.micro_f1:.3f}", f"{exact.f1:.3f}"]
        assert measured == [gcff, micro, gcff_exact], f"{name}, {how}"
