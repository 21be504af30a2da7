"""One CLI vocabulary: an option name means the same thing in every subcommand (the table in
``ompl_social/cli/common.py``), read from the parser every subcommand registers."""

from __future__ import annotations

import argparse

import pytest

from ompl_social.cli import build_parser
from ompl_social.ranges import SEED_MAX


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _options(name: str) -> list[tuple[str, argparse.Action]]:
    """``(subcommand, action)`` for every subcommand that has option ``name``."""
    return [(cmd, a) for cmd, p in _subcommands().items() for a in p._actions
            if name in a.option_strings]


def test_every_subcommand_is_registered_once():
    names = set(_subcommands())
    assert {"show", "groups", "calibrate", "plan", "bench", "cruise", "table2", "table3",
            "crowd", "demo", "ros2", "ros2-figures", "bridge", "sim-vehicle"} <= names


def test_every_seed_defaults_to_0_and_takes_every_seed_up_to_seed_max():
    seeds = _options("--seed")
    assert {cmd for cmd, _ in seeds} == {"plan", "bench", "cruise", "table2", "table3",
                                         "crowd", "demo", "calibrate"}
    for cmd, a in seeds:
        assert a.default == 0, cmd
        assert a.type(str(SEED_MAX)) == SEED_MAX, cmd
        for bad in (str(SEED_MAX + 1), "-1"):
            with pytest.raises(argparse.ArgumentTypeError):
                a.type(bad)


def test_out_is_always_a_folder():
    outs = _options("--out")
    assert {cmd for cmd, _ in outs} == {"bench", "table2", "table3", "crowd", "demo",
                                        "ros2-figures"}
    for cmd, a in outs:
        assert a.metavar == "DIR" and a.help.startswith("output folder"), cmd


def test_a_figure_is_always_png_and_a_file_is_named_by_its_format():
    pngs = _options("--png")
    assert {cmd for cmd, _ in pngs} == {"show", "plan", "cruise", "groups", "crowd"}
    assert all(a.metavar == "FIG.png" for _, a in pngs)
    for option, metavar in (("--json", "FILE"), ("--csv", "PRED.csv"),
                            ("--yaml", "PARAMS.yaml"), ("--gif", "ANIM.gif"),
                            ("--mcap", "RUN.mcap")):
        for cmd, a in _options(option):
            assert a.metavar == metavar, (cmd, option)


def test_scene_time_is_at_and_a_planning_budget_is_time():
    ats = _options("--at")
    assert {cmd for cmd, _ in ats} == {"show", "plan"}
    assert all(a.help.startswith("scene time") and a.default == 0.0 for _, a in ats)
    times = _options("--time")
    assert {cmd for cmd, _ in times} == {"plan", "bench", "cruise", "table2", "table3"}
    assert all(a.help.startswith("planning budget") for _, a in times)
    assert not _options("--plan-time")


def test_speed_is_max_speed_and_planners_are_a_list():
    speeds = _options("--max-speed")
    assert {"cruise", "table2", "table3", "crowd", "bridge"} <= {cmd for cmd, _ in speeds}
    assert not _options("--speed")
    for cmd, a in _options("--planners"):
        assert a.nargs == "+", cmd
    # --planner is always one planner name; the bridge's plug-in is a --navigator
    planners = _options("--planner")
    assert {"plan", "cruise", "ros2"} <= {cmd for cmd, _ in planners}
    for cmd, a in planners:
        assert a.nargs is None and a.metavar == "NAME", cmd
    assert [(cmd, a.metavar) for cmd, a in _options("--navigator")] == [("bridge",
                                                                           "FILE.py:FACTORY")]


def test_workers_and_iterations_share_their_range():
    for option, hi in (("--workers", 256), ("--iterations", 10**8)):
        found = _options(option)
        assert len(found) >= 3, option
        for cmd, a in found:
            assert a.type(str(hi)) == hi, (cmd, option)
            with pytest.raises(argparse.ArgumentTypeError):
                a.type(str(hi + 1))
