"""Hostile files named by an option or argument besides the scenario: ``groups --params`` /
``calibrate --params`` (:func:`~ompl_social.experiments.calibration.read_params_file`) read
through the scenario's YAML reader (so :mod:`ompl_social.inputs`), and ``ros2-figures``
checks its MCAP with :func:`ompl_social.inputs.check_regular`. A FIFO (reading would wait
for a writer forever), ``/dev/zero`` (endless), a folder, an alias bomb, a 400-digit number,
a list as a key, a non-UTF-8 file: exit 2, one line naming the file, nothing written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ompl_social.errors import DataError
from ompl_social.experiments.calibration import read_params_file

DATA = Path(__file__).resolve().parent.parent / "data"
PARTY = DATA / "cocktail_party.csv"

BOMB = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
    f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
    f"*{chr(97 + i)}, *{chr(97 + i)}]\n" for i in range(8))

#: (file content, phrases the one line holds besides the file name)
BAD_FILES = {
    "huge_int": ("a_thres: " + "7" * 400 + "\n", ["a_thres", "expected a finite number"]),
    "huge_float": ("a_thres: 1.0e+308\n", ["a_thres"]),
    "list_key": ("? [1, 2]\n: 3\n", []),
    "alias_bomb": (BOMB, ["aliases"]),
    "not_utf8": (b"a_thres: 0.5 # \xff\xfe\n", ["not UTF-8"]),
    "nested": ("a_thres: " + "[" * 5000 + "]" * 5000 + "\n", []),
    "not_number": ("a_thres: high\n", ["expected a number"]),
    "unknown": ("bogus: 1\n", ["unknown"]),
    "nan": ("a_thres: .nan\n", ["a_thres"]),
}


@pytest.fixture
def specials(tmp_path):
    """Paths that are not regular files: a FIFO nobody writes, a device, a folder."""
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    (tmp_path / "folder").mkdir()
    return {"fifo": (str(fifo), "named pipe"), "zero": ("/dev/zero", "character device"),
            "folder": (str(tmp_path / "folder"), "folder"),
            "missing": (str(tmp_path / "none.yaml"), "file not found")}


def _listing(d: Path) -> set[tuple[str, int]]:
    return {(str(p), p.stat().st_size) for p in d.rglob("*") if not p.is_fifo()}


def _refused(args: list[str], cwd: Path, *needles: str) -> str:
    before = _listing(cwd)
    p = subprocess.run([sys.executable, "-m", "ompl_social", *args], capture_output=True,
                       text=True, cwd=cwd, timeout=30, stdin=subprocess.DEVNULL)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, (args, p.stderr)
    assert "Traceback" not in p.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    assert _listing(cwd) == before
    return lines[0]


@pytest.mark.parametrize("kind", ["fifo", "zero", "folder", "missing"])
def test_params_that_is_not_a_regular_file_is_refused(tmp_path, specials, kind):
    path, needle = specials[kind]
    _refused(["groups", str(PARTY), "--params", path, "--csv", "o.csv"], tmp_path, path,
             needle)
    _refused(["calibrate", str(PARTY), "--params", path, "--yaml", "p.yaml"], tmp_path, path,
             needle)


@pytest.mark.parametrize("kind", ["fifo", "zero", "folder", "missing"])
def test_ros2_figures_refuses_a_recording_that_is_not_a_regular_file(tmp_path, specials, kind):
    path, needle = specials[kind]
    _refused(["ros2-figures", path, "--out", "d"], tmp_path, path, needle)


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_a_hostile_params_file_is_one_located_line(tmp_path, name):
    text, needles = BAD_FILES[name]
    path = tmp_path / "p.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    with pytest.raises(DataError) as e:
        read_params_file(path)
    msg = str(e.value)
    assert "\n" not in msg and len(msg) < 400 and msg.startswith(str(path)), msg
    for n in needles:
        assert n in msg, msg


def test_a_hostile_params_file_through_groups_writes_nothing(tmp_path):
    (tmp_path / "p.yaml").write_text(BOMB)
    _refused(["groups", str(PARTY), "--params", "p.yaml", "--csv", "o.csv"], tmp_path,
             "p.yaml", "aliases")


def test_a_yaml_1_1_exponent_without_a_dot_is_a_number(tmp_path):
    """``1e-1`` is a string to YAML 1.1; a params file reads it as the number it means."""
    path = tmp_path / "p.yaml"
    path.write_text("a_thres: 6e-1\nmotion_speed: 4E-1\n")
    p = read_params_file(path)
    assert (p.a_thres, p.motion_speed) == (0.6, 0.4)
