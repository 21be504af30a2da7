"""The ``ompl-social`` entry point and the ``show`` command, run as a user would."""

from __future__ import annotations

import struct


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_help_lists_subcommands(cli):
    r = cli("--help")
    assert r.returncode == 0
    for name in ("show", "groups"):
        assert name in r.stdout


def test_show_prints_groups_and_writes_figure(tmp_path, cli):
    out = tmp_path / "fig.png"
    r = cli("show", "default", "--png", str(out))
    assert r.returncode == 0, r.stderr
    assert "6 groups" in r.stdout
    rows = [line for line in r.stdout.splitlines() if line.startswith("G")]
    assert len(rows) == 6
    assert all("no admissible OOP" not in line for line in rows)
    w, h = png_size(out)
    assert w > 1000 and h > 500
    assert "leaked" not in r.stderr


def test_show_unknown_scenario_and_unwritable_output(tmp_path, cli):
    r = cli("show", "nowhere")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "built-in" in r.stderr
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = cli("show", "default", "--png", str(blocker / "fig.png"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "cannot write" in r.stderr
