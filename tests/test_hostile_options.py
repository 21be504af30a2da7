"""Hostile option values: every numeric option of show, cruise (and table2 / table3, which
share its options), demo, crowd, bridge and sim-vehicle refuses a negative, zero, NaN,
infinite, huge or mistyped value while parsing: exit 2, one line naming the option and the
range, nothing written. Each case stops at argument parsing (well under 2 s)."""

from __future__ import annotations

import subprocess
import sys

import pytest

#: (subcommand and required arguments, option, values refused, range the message names)
CASES = [
    (["show", "default"], "--time", ["-1", "nan", "inf", "x", "1e300"], "[0, 1e+09] s"),
    (["cruise", "default"], "--seed", ["-1", "1.5", "1e3", "9" * 40], "[0, 9223372036854775807]"),
    (["cruise", "default"], "--r-rob", ["0", "nan", "inf", "1e300"], "(0, 100] m"),
    (["cruise", "default"], "--plan-time", ["0", "-inf", "1e300"], "(0, 3600] s"),
    (["cruise", "default"], "--iterations", ["0", "1e9", "ten"], "[1, 100000000]"),
    (["cruise", "default"], "--speed", ["0", "nan", "21"], "(0, 20] m/s"),
    (["cruise", "default"], "--noise", ["-0.1", "inf", "11"], "[0, 10] m"),
    (["cruise", "default"], "--max-cycles", ["0", "-5", "10000000"], "[1, 1000000]"),
    (["table3", "--out", "t3"], "--plan-time", ["inf"], "(0, 3600] s"),
    (["demo"], "--seed", ["-1", "nan"], "[0, 9223372036854775807]"),
    (["crowd", "x.csv", "--out", "o"], "--fps", ["0", "nan", "1001"], "(0, 1000]"),
    (["crowd", "x.csv", "--out", "o"], "--episodes", ["0", "1e3", "100001"], "[1, 100000]"),
    (["crowd", "x.csv", "--out", "o"], "--workers", ["0", "257"], "[1, 256]"),
    (["crowd", "x.csv", "--out", "o"], "--dt", ["0", "inf", "101"], "(0, 100] s"),
    (["crowd", "x.csv", "--out", "o"], "--max-speed", ["-1", "nan"], "(0, 100] m/s"),
    (["bridge", "--mocap", "udp:127.0.0.1:0", "--scenario", "default"], "--rate",
     ["2", "nan", "101"], "(2, 100] Hz"),
    (["bridge", "--mocap", "udp:127.0.0.1:0", "--scenario", "default"], "--pose-timeout",
     ["0", "inf", "1e9"], "(0, 3600] s"),
    (["bridge", "--mocap", "udp:127.0.0.1:0", "--scenario", "default"], "--yaw-offset",
     ["nan", "7"], "[-6.28319, 6.28319] rad"),
    (["sim-vehicle"], "--mocap-rate", ["0", "inf"], "(0, 1000] Hz"),
    (["sim-vehicle"], "--duration", ["-1", "1e300"], "(0, 3.2e+07] s"),
]


@pytest.mark.parametrize("args, option, values, accepted", CASES,
                         ids=[f"{c[0][0]}{c[1]}" for c in CASES])
def test_a_hostile_option_value_is_refused_while_parsing(tmp_path, args, option, values,
                                                          accepted):
    for value in values:
        # OPTION=VALUE: argparse would read a lone "-inf" as an option name
        p = subprocess.run([sys.executable, "-m", "ompl_social", *args, f"{option}={value}"],
                           capture_output=True, text=True, cwd=tmp_path, timeout=60,
                           stdin=subprocess.DEVNULL)
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1, (value, p.stderr)
        assert f"argument {option}: expected " in lines[0] and accepted in lines[0], lines[0]
        assert list(tmp_path.iterdir()) == []
