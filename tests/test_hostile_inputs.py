"""Hostile input files and sizes: FIFOs, devices, folders, deep nesting, huge numbers, crowds
too large to hold, through every reader (scenario, params_file, labelled CSV, recordings)
and the API. Each is one located line (a ScenarioError / DataError), never a hang, a
traceback or an allocation of the size asked for."""

from __future__ import annotations

import os

import numpy as np
import pytest

from ompl_social.errors import DataError, OmplSocialError, ScenarioError
from ompl_social.experiments.evaluation import read_frames
from ompl_social.inputs import read_text
from ompl_social.model.params import SocialParams
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.crowd import read_recording
from ompl_social.scene.loader import load_scenario
from ompl_social.scene.scenario import MAX_PEOPLE, Person, Robot, Scenario

GOOD = """\
name: t
map: {bounds: [0, 0, 10, 10]}
robot: {x: 1.0, y: 1.0, radius: 0.25}
people:
  - {id: a, x: 5.0, y: 5.0, heading: 0}
"""


@pytest.fixture
def specials(tmp_path):
    """Paths that are not regular files: a FIFO (no writer: reading would block forever),
    devices, a symbolic link to a folder, a link loop."""
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    (tmp_path / "dir.yaml").symlink_to(tmp_path)
    (tmp_path / "loop.yaml").symlink_to(tmp_path / "loop.yaml")
    return {"fifo": (fifo, "named pipe"), "zero": ("/dev/zero", "character device"),
            "null": ("/dev/null", "character device"), "dir": (tmp_path / "dir.yaml", "folder"),
            "loop": (tmp_path / "loop.yaml", "loop"),
            "under_file": (tmp_path / "plain" / "x.yaml", "not found")}


def _one_line(exc: BaseException, *needles: str) -> None:
    msg = str(exc)
    assert "\n" not in msg and len(msg) < 400, msg
    for n in needles:
        assert n in msg, msg


@pytest.mark.parametrize("kind", ["fifo", "zero", "null", "dir", "loop", "under_file"])
def test_every_reader_refuses_a_path_that_is_not_a_regular_file(tmp_path, specials, kind):
    (tmp_path / "plain").write_text("x")
    path, needle = specials[kind]
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(path))
    _one_line(e.value, str(path), needle)
    with pytest.raises(DataError) as e:
        read_frames(path)
    _one_line(e.value, str(path), needle)
    with pytest.raises(DataError) as e:
        read_recording(path, "txt")
    _one_line(e.value, str(path), needle)
    sc = tmp_path / "s.yaml"
    sc.write_text(GOOD + f"params_file: {path}\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(sc))
    _one_line(e.value, f"{sc}:6: params_file", needle)


def test_an_oversized_file_is_refused_before_it_is_read(tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.truncate(5 * 2**20)  # sparse: 5 MiB of zeros that take no disk space
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(big))
    _one_line(e.value, "5 MiB", "at most 4 MiB")
    with pytest.raises(ValueError, match="at most 1 MiB"):
        read_text(big, ValueError, max_bytes=2**20)


_PEOPLE = "".join(f"  - {{id: p{i}, x: {0.5 + (i % 60) * 0.25}, y: {0.5 + (i // 60) * 0.25}, "
                  "heading: 0}\n" for i in range(MAX_PEOPLE + 1))


@pytest.mark.parametrize("text, needles", [
    ("map: " + "[" * 5000 + "]" * 5000 + "\n", ["s.yaml:1", "nest"]),
    ("".join("  " * i + f"k{i}:\n" for i in range(1500)), ["s.yaml:", "nest"]),
    (GOOD.replace("heading: 0", "heading: " + "7" * 5000), ["s.yaml:5", "5000 characters"]),
    (GOOD.replace("x: 1.0, y: 1.0", "x: 1.0e10, y: 1.0"), ["robot.x", "at most 1e+09"]),
    (GOOD.replace("[0, 0, 10, 10]", "[0, 0, 201, 10]"), ["map.bounds", "at most 200 m"]),
    (GOOD.replace("  - {id: a, x: 5.0, y: 5.0, heading: 0}\n", _PEOPLE),
     ["s.yaml:4: people", f"{MAX_PEOPLE + 1} people", f"at most {MAX_PEOPLE}"]),
    (GOOD + "obstacles: [{polygon: [" + ", ".join(f"[{i % 7}, {i % 5}]" for i in range(1001))
     + "]}]\n", ["obstacles[0].polygon", "1001 vertices"]),
    (GOOD.replace("heading: 0}", "waypoints: [" + ", ".join(
        f"{{t: {i + 1}, x: 5, y: 5}}" for i in range(10_001)) + "]}"),
     ["people[0].waypoints", "10001 waypoints"]),
    (GOOD + "  - {id: b, x: 5.0, y: 5.1, heading: 1}\n",
     ["s.yaml:6: people[1]", "0.1 m from 'a'", "at least 0.2 m apart"]),
    (GOOD + "  - {id: b, x: 5.0, y: 5.0, heading: 1}\n", ["people[1]", "0 m from 'a'"]),
])
def test_hostile_sizes_are_located_one_line_errors(tmp_path, text, needles):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(path))
    _one_line(e.value, str(path), *needles)


def test_a_scenario_built_in_code_is_held_to_the_same_bounds():
    with pytest.raises(ScenarioError, match="map.bounds: the map's sides must be at most 200 m"):
        Scenario("big", (0.0, 0.0, 100_000.0, 10.0), (), (), Robot(1, 1))
    with pytest.raises(ScenarioError, match="map.bounds: expected finite numbers"):
        Scenario("nan", (0.0, 0.0, float("nan"), 10.0), (), (), Robot(1, 1))
    with pytest.raises(ScenarioError, match="robot: expected finite x, y, heading"):
        Scenario("r", (0.0, 0.0, 10.0, 10.0), (), (), Robot(float("nan"), 1))
    twins = (Person("a", 1.0, 1.0, 0.0), Person("a", 5.0, 5.0, 0.0))
    with pytest.raises(ScenarioError, match=r"people\[1\].id: duplicate person id 'a'"):
        Scenario("d", (0.0, 0.0, 10.0, 10.0), (), twins, Robot(1, 1))
    sc = load_scenario("sta6_dyn0")
    with pytest.raises(ScenarioError, match=f"at most {MAX_PEOPLE} are accepted"):
        analyse_scene(sc, poses=np.zeros((MAX_PEOPLE + 1, 3)))


def test_a_frame_too_large_to_group_is_refused_before_allocating(tmp_path):
    n = 100_000
    csv = tmp_path / "crowd.csv"
    csv.write_text("frame,person,x,y,theta\n" + "".join(f"1,{i},{i % 300},{i // 300},0\n"
                                                     for i in range(n)))
    with pytest.raises(DataError) as e:
        read_frames(csv)
    _one_line(e.value, f"{csv}:2: frame '1' has {n} people", f"at most {MAX_PEOPLE}")
    txt = tmp_path / "crowd.txt"
    txt.write_text("".join(f"0 {i} {(i % 300) * 0.5} {(i // 300) * 0.5}\n" for i in range(n)))
    with pytest.raises(DataError) as e:
        read_recording(txt)
    _one_line(e.value, f"frame 0 has {n} people")


def test_errors_are_omplsocial_errors():
    # the CLI turns exactly these into one line and exit status 2
    assert issubclass(ScenarioError, OmplSocialError) and issubclass(DataError, OmplSocialError)
    assert SocialParams().oop_reach == pytest.approx(7.6)


@pytest.mark.parametrize("kind", ["fifo", "zero", "dir", "loop", "under_file"])
def test_check_regular_refuses_what_read_text_refuses(tmp_path, specials, kind):
    from ompl_social.inputs import check_regular

    (tmp_path / "plain").write_text("x")
    path, needle = specials[kind]
    with pytest.raises(ValueError, match=needle):
        check_regular(path, ValueError)
    assert check_regular(tmp_path / "plain", ValueError) == tmp_path / "plain"
