"""Recorded crowds: the four readers, time and presence, heading rules, bad files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from support import DATA, run_cli

from ompl_social.errors import DataError
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.crowd import SLOW, guess_format, parse_lines, read_recording


def write(tmp_path, name, lines):
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_obsmat_columns_time_and_file_velocities(tmp_path):
    # frame id x z y vx vz vy; frames 6 apart (seq_eth), 2.5 fps -> 0.4 s a step
    p = write(tmp_path, "obsmat.txt", [
        "780 1 1.0 0.0 2.0 1.0 0.0 0.0",
        "786 1 1.4 0.0 2.0 1.0 0.0 0.5",
        "792 1 1.8 0.0 2.2 0.0 0.0 0.5",
        "786 2 5.0 0.0 5.0 0.0 0.0 0.0",
    ])
    rec = read_recording(p)
    assert guess_format(p) == "obsmat"
    assert rec.dt == pytest.approx(0.4)
    tr = {t.id: t for t in rec.tracks}
    np.testing.assert_allclose(tr["1"].t, [0.0, 0.4, 0.8])
    np.testing.assert_allclose(tr["1"].xy[:, 1], [2.0, 2.0, 2.2])  # y is the 5th column
    ids, poses, vel = rec.state(0.6)  # half-way between the 2nd and 3rd frames
    assert ids == ("1",)  # person 2 appears at 0.4 s and leaves at once
    np.testing.assert_allclose(poses[0, :2], [1.6, 2.1])
    np.testing.assert_allclose(vel[0], [0.5, 0.5])  # the file's vx, vy interpolated
    assert rec.present_ids(0.4) == ("1", "2")
    assert rec.bounds == pytest.approx((0.0, 1.0, 6.0, 6.0))  # data plus 1 m


def test_txt_segment_velocity_and_heading_kept_when_slow(tmp_path):
    # walks +y, then stands: the heading stays +y while standing
    p = write(tmp_path, "biwi.txt", ["0\t7\t0\t0", "10\t7\t0\t1", "20\t7\t0\t1",
                                      "30,7,0.01,1"])
    rec = read_recording(p, "txt")
    (x, y, h), v = rec.tracks[0].state(0.2)
    assert (x, y) == pytest.approx((0.0, 0.5))
    assert v == pytest.approx((0.0, 2.5))  # the segment's velocity, not a blend
    assert h == pytest.approx(math.pi / 2)
    (_, _, h_stand), v_stand = rec.tracks[0].state(1.0)
    assert math.hypot(*v_stand) < SLOW
    assert h_stand == pytest.approx(math.pi / 2)  # kept, not atan2(0, 0.025) = 0


def test_trajnet_scene_fps_and_tracks(tmp_path):
    lines = [json.dumps({"scene": {"id": 0, "p": 3, "s": 0, "e": 2, "fps": 5.0}})]
    lines += [json.dumps({"track": {"f": f, "p": 3, "x": 0.5 * k, "y": 1.0}})
              for k, f in enumerate((0, 1, 2))]
    lines.append(json.dumps({"track": {"f": 2, "p": 4, "x": 9.0, "y": 9.0}}))
    rec = read_recording(write(tmp_path, "scene.ndjson", lines))
    assert rec.dt == pytest.approx(0.2)  # the scene's fps
    assert set(rec.ids) == {"3", "4"}
    ids, poses, vel = rec.state(0.3)
    assert ids == ("3",)
    assert poses[0, 0] == pytest.approx(0.75)
    assert vel[0] == pytest.approx([2.5, 0.0])
    assert rec.present_ids(0.4) == ("3", "4")


def test_project_csv_matches_its_rows():
    rec = read_recording(DATA / "eth_ucy_zara01.csv")
    assert rec.dt == pytest.approx(0.4)  # every 10th video frame at 25 fps
    assert len(rec.tracks) == 148
    rows = [r.split(",") for r in (DATA / "eth_ucy_zara01.csv").read_text().splitlines()[1:]]
    for r in rows[::997]:
        t = (float(r[0]) - 1) / 10 * 0.4
        ids, poses, vel = rec.state(t)
        k = ids.index(r[1])
        np.testing.assert_allclose(poses[k], [float(r[2]), float(r[3]), float(r[4])])
        np.testing.assert_allclose(vel[k], [float(r[5]), float(r[6])])


def test_snapshot_scenario_and_waypoint_scenario_agree():
    rec = read_recording(DATA / "eth_ucy_seq_hotel.csv")
    t = 20.0
    ids, poses, vel = rec.state(t)
    snap = rec.scenario_at(t)
    assert snap.ids == ids
    np.testing.assert_allclose(snap.poses(0.0)[:, :2], poses[:, :2])
    # walkers face along the velocity: the file's theta is atan2(vy, vx) to 5 decimals
    np.testing.assert_allclose(snap.poses(0.0)[:, 2], poses[:, 2], atol=1e-4)
    slow = np.hypot(*vel.T) < SLOW
    np.testing.assert_allclose(snap.velocities(0.0)[~slow], vel[~slow])
    assert np.all(snap.velocities(0.0)[slow] == 0)
    an = analyse_scene(snap)  # a perception step on the recorded people runs as on any scene
    assert len(an.labels) == len(ids)
    sc = rec.to_scenario(start=10.0, end=40.0)
    assert set(ids) <= set(sc.ids)
    at = sc.poses(t - 10.0)
    for pid, pose in zip(ids, poses, strict=True):
        np.testing.assert_allclose(at[sc.ids.index(pid), :2], pose[:2], atol=1e-9)


@pytest.mark.parametrize(("fmt", "lines", "message"), [
    ("txt", ["0 1 2"], "t.txt:1: expected 4 columns (frame id x y), got 3"),
    ("txt", ["0 1 2 3", "10 1 nan 3"], "t.txt:2: x: expected a finite number"),
    ("txt", ["0 1 2 3", "10 1 1e9 3"], "t.txt:2: x: expected a finite number of magnitude"),
    ("txt", ["0 1 2 3", "0 1 2 4"], "t.txt:2: person 1 appears twice in frame 0 (also line 1)"),
    ("txt", ["# nothing"], "t.txt: no data rows"),
    ("txt", ["0 1 0 0", "10 1 5000 0"], "t.txt: x, y: the recorded area is 5002 m across; "
     "at most 200 m"),
    ("obsmat", ["1 2 3 4"], "t.txt:1: expected 8 columns (frame id x z y vx vz vy), got 4"),
    ("trajnet", ["{not json"], "t.txt:1: not a JSON object"),
    ("trajnet", ['{"track": {"f": 1, "p": 2, "x": "a", "y": 0}}'],
     "t.txt:1: track.x: expected a number, got 'a'"),
    ("trajnet", ['{"track": {"f": 1, "p": 2}}'], "t.txt:1: track: expected the keys f, p, x, y"),
    ("csv", ["frame,id,x,y", "1,2,3,4"], "t.txt:1: missing column(s) person"),
    ("csv", ["frame,person,x,y", "1,2,3"], "t.txt:2: expected 4 columns"),
    ("yaml", ["0 1 2 3"], "t.txt: unknown format 'yaml'; accepted: obsmat, txt, trajnet, csv"),
])
def test_bad_files_name_file_line_and_field(fmt, lines, message):
    with pytest.raises(DataError) as err:
        parse_lines(lines, fmt, "t.txt")
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_cli_bad_file_one_line_exit_2_nothing_written(tmp_path):
    bad = write(tmp_path, "bad.txt", ["0 1 2 3", "10 1 inf 3"])
    out = tmp_path / "out"
    r = run_cli("crowd", str(bad), "--out", str(out), timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0
    assert "bad.txt:2: x: expected a finite number" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()
    r = run_cli("crowd", str(tmp_path / "missing.txt"), "--out", str(out), timeout=120)
    assert r.returncode == 2 and "missing.txt: file not found" in r.stderr
    assert not out.exists()


def test_scenario_file_with_a_crowd_key(tmp_path):
    from ompl_social.scene.loader import load_scenario

    y = tmp_path / "street.yaml"
    y.write_text(f"""name: street
crowd: {{file: {DATA / 'eth_ucy_zara01.csv'}, start: 10, end: 40}}
obstacles:
  - circle: {{x: 0, y: 6, radius: 0.5}}
robot: {{x: -6, y: 12}}
people:
  - {{id: guide, x: -5, y: 12, heading: 0}}
""")
    sc = load_scenario(y)
    rec = read_recording(DATA / "eth_ucy_zara01.csv")
    assert sc.name == "street" and sc.bounds == rec.bounds and len(sc.obstacles) == 1
    assert sc.ids[0] == "guide"
    overlap = {tr.id for tr in rec.tracks if tr.end >= 10 and tr.start <= 40}
    assert set(sc.ids[1:]) == overlap
    ids, poses, _ = rec.state(25.0)
    at = sc.poses(15.0)
    for pid, pose in zip(ids, poses, strict=True):
        np.testing.assert_allclose(at[sc.ids.index(pid), :2], pose[:2], atol=1e-9)


@pytest.mark.parametrize(("crowd", "message"), [
    ("{file: missing.txt}", "s.yaml:1: crowd.file: "),
    ("{file: bad.txt}", "crowd.file: "),
    ("{file: ok.txt, start: 5, end: 2}", "s.yaml:1: crowd: expected 0 <= start < end"),
    ("{file: ok.txt, format: xls}", "s.yaml:1: crowd.format: unknown format 'xls'"),
    ("{file: ok.txt, speed: 2}", "s.yaml:1: crowd.speed: unknown key 'speed'"),
])
def test_crowd_key_errors(tmp_path, crowd, message):
    from ompl_social.errors import ScenarioError
    from ompl_social.scene.loader import load_scenario

    write(tmp_path, "ok.txt", ["0 1 0 0", "10 1 1 0", "20 1 2 0"])
    write(tmp_path, "bad.txt", ["0 1 0 0", "10 1 x 0"])
    y = write(tmp_path, "s.yaml", [f"crowd: {crowd}", "robot: {x: 1, y: 0}"])
    with pytest.raises(ScenarioError) as err:
        load_scenario(y)
    assert message in str(err.value)
    assert "\n" not in str(err.value)
    if "bad" in crowd:
        assert "bad.txt:2: x: expected a number, got 'x'" in str(err.value)
