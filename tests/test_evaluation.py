"""Reading frames, writing predictions, GCFF scoring, per-size scores, velocity estimates."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from support import DATA

from ompl_social.errors import DataError
from ompl_social.experiments.evaluation import (
    Frame,
    estimate_velocities,
    frame_times,
    match_groups,
    read_frames,
    score_by_size,
    score_frames,
    write_predictions,
)


def L(*xs):
    return np.array(xs, dtype=np.int64)


# --- score_frames: the conventions of data/README.md ------------------------------------

def test_no_detections_and_no_truth_is_perfect():
    s = score_frames([L(0, 1, 2)], [L(0, 1, 2)])
    assert (s.precision, s.recall, s.f1) == (1.0, 1.0, 1.0)
    assert (s.tp, s.fp, s.fn) == (0, 0, 0)
    assert s.micro_f1 == 0.0  # nothing to count


def test_none_detected():
    s = score_frames([L(0, 0, 1)], [L(0, 1, 2)])
    assert (s.precision, s.recall, s.f1) == (1.0, 0.0, 0.0)
    assert (s.tp, s.fp, s.fn) == (0, 0, 1)


def test_nothing_true():
    s = score_frames([L(0, 1, 2)], [L(0, 0, 1)])
    assert (s.precision, s.recall) == (0.0, 1.0)
    assert (s.tp, s.fp, s.fn) == (0, 1, 0)


def test_tolerance_two_thirds_versus_exact():
    truth, pred = [L(0, 0, 1, 2)], [L(0, 0, 0, 1)]  # detected trio vs true pair: 2/3
    assert score_frames(truth, pred, 2 / 3).f1 == 1.0
    assert score_frames(truth, pred, 1.0).f1 == 0.0
    # 2 of a true quartet detected: 2/4 < 2/3
    assert score_frames([L(0, 0, 0, 0)], [L(0, 0, 1, 2)], 2 / 3).tp == 0


def test_singletons_ignored_and_labels_arbitrary():
    s = score_frames([L(5, 5, 9, 7)], [L(1, 1, 0, 2)])
    assert (s.tp, s.fp, s.fn, s.f1) == (1, 0, 0, 1.0)


def test_frame_average_versus_micro():
    truth = [L(0, 0, 1, 1), L(0, 1, 2)]
    pred = [L(0, 0, 1, 2), L(0, 1, 2)]  # frame 1: P 1, R 1/2; frame 2: empty both
    s = score_frames(truth, pred)
    assert s.precision == pytest.approx(1.0) and s.recall == pytest.approx(0.75)
    assert s.f1 == pytest.approx(2 * 0.75 / 1.75)
    assert (s.micro_precision, s.micro_recall) == (1.0, 0.5)


def test_match_groups_one_to_one():
    d = [frozenset({0, 1, 2})]
    t = [frozenset({0, 1}), frozenset({1, 2})]
    assert match_groups(d, t, 2 / 3) == (1, 0, 1)


def test_score_by_size():
    # pair found, trio all alone, quartet found, two strangers joined
    truth = [L(0, 0, 1, 1, 1, 2, 2, 2, 2, 3, 4)]
    pred = [L(0, 0, 1, 2, 3, 4, 4, 4, 4, 5, 5)]
    by = {s.label: s for s in score_by_size(truth, pred)}
    assert (by["2"].n_true, by["2"].recall) == (1, 1.0)
    assert (by["3"].n_true, by["3"].recall) == (1, 0.0)
    assert (by["4+"].n_true, by["4+"].recall, by["4+"].precision) == (1, 1.0, 1.0)
    assert by["2"].n_detected == 2 and by["2"].precision == 0.5  # the strangers' pair
    assert np.isnan(by["3"].precision)


# --- files ------------------------------------------------------------------------------

def _write(path, header, rows):
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def test_read_and_write_round_trip(tmp_path):
    src = _write(tmp_path / "a.csv", ["frame", "person", "x", "y", "theta", "group"],
                 [[1, "p", 0, 0, 0, 0], [1, "q", 1, 0, 3.14, 0], [2, "p", 0, 0, 0, 4]])
    frames, rows, cols = read_frames(src)
    assert [f.frame for f in frames] == ["1", "2"]
    assert frames[0].velocities is None and frames[0].groups.tolist() == [0, 0]
    out = tmp_path / "b.csv"
    write_predictions(out, rows, cols, frames, [L(0, 0), L(0)])
    back = list(csv.DictReader(out.open()))
    assert [r["predicted"] for r in back] == ["0", "0", "0"]
    assert [r["group"] for r in back] == ["0", "0", "4"]


@pytest.mark.parametrize("rows, match", [
    ([[1, "p", "nan", 0, 0]], r":2: column 'x': value is not finite"),
    ([[1, "p", 0, 0, 0], [1, "q", 0, "abc", 0]], r":3: column 'y': expected a number"),
    ([[1, "p", 0, 0, 0], [1, "p", 1, 0, 0]], "duplicate person"),
])
def test_bad_values_raise_data_error(tmp_path, rows, match):
    src = _write(tmp_path / "bad.csv", ["frame", "person", "x", "y", "theta"], rows)
    with pytest.raises(DataError, match=match):
        read_frames(src)


def test_missing_column_and_file(tmp_path):
    src = _write(tmp_path / "bad.csv", ["frame", "person", "x", "y"], [[1, "p", 0, 0]])
    with pytest.raises(DataError, match="missing column.*theta"):
        read_frames(src)
    with pytest.raises(DataError, match="file not found"):
        read_frames(tmp_path / "nope.csv")


# --- velocity estimates -----------------------------------------------------------------

def test_estimate_velocities_constant_motion(tmp_path):
    rows = []
    for k, t in enumerate([0, 10, 20, 40]):  # frame numbers, 0.04 s each; one gap
        rows.append([t, "w", 0.05 * t, -0.02 * t, 0])  # 1.25 m/s along x, -0.5 m/s along y
        if k == 1:
            rows.append([t, "alone", 3.0, 3.0, 0])
    frames, _, _ = read_frames(_write(tmp_path / "v.csv", ["frame", "person", "x", "y",
                                                           "theta"], rows))
    est = estimate_velocities(frames, 0.04)
    for f in est:
        k = f.ids.index("w")
        assert f.velocities[k] == pytest.approx([1.25, -0.5])
    assert est[1].velocities[est[1].ids.index("alone")].tolist() == [0.0, 0.0]
    assert frames[0].velocities is None  # the input frames are not modified


def test_estimate_velocities_needs_numeric_frames(tmp_path):
    frames, _, _ = read_frames(_write(tmp_path / "v.csv", ["frame", "person", "x", "y",
                                                           "theta"], [["a", "p", 0, 0, 0]]))
    with pytest.raises(DataError, match="numbers"):
        estimate_velocities(frames, 1.0)
    with pytest.raises(ValueError):
        estimate_velocities(frames, 0.0)


def test_frame_times_inferred_from_velocities_and_given():
    from ompl_social.experiments.evaluation import frame_times

    frames, _, _ = read_frames(DATA / "eth_ucy_zara01.csv")
    t = frame_times(frames[:50])
    # frame numbers at 25 Hz: 0.04 s per unit, inferred from distance / speed
    assert (t[1] - t[0]) / (float(frames[1].frame) - float(frames[0].frame)) == \
        pytest.approx(0.04, rel=0.02)
    assert frame_times(frames[:3], 0.5).tolist() == [0.5 * float(f.frame) for f in frames[:3]]
    party, _, _ = read_frames(DATA / "cocktail_party.csv")
    # its frame ids are UNIX times in microseconds: read as such, about 5 s apart
    t = frame_times(party[:5])
    assert t.tolist() == [1e-6 * float(f.frame) for f in party[:5]]
    assert np.diff(t) == pytest.approx([5.0] * 4, abs=0.1)
    numbered = [Frame(str(k), f.ids, f.poses, None, f.groups, f.rows)
                for k, f in enumerate(party[:5])]
    with pytest.raises(DataError, match="--frame-time"):
        frame_times(numbered)
    with pytest.raises(DataError, match=r"must be a number in \(0, 3600\] s"):
        frame_times(party[:5], -1.0)


@pytest.mark.parametrize("unit", [1.0, 1e-3, 1e-6, 1e-9])
def test_unix_time_stamps_in_any_unit_are_recognised(unit):
    from ompl_social.experiments.evaluation import epoch_unit

    stamps = np.array([1.7e9, 1.7e9 + 0.04, 1.7e9 + 600.0]) / unit
    assert epoch_unit(stamps) == unit
    # frame numbers, a recording's seconds since its start, dates before 2000 or after 2100
    for other in ([0.0, 1.0, 2.0], [12.5, 30.0], [9e8, 9.1e8], [4.2e9], [5e12], []):
        assert epoch_unit(np.array(other)) is None


def test_flicker_counts_changes_of_fellow_members():
    from ompl_social.experiments.evaluation import Frame, flicker_per_minute

    fr = [Frame(str(k), ("a", "b", "c"), np.zeros((3, 3)), None, None, (0, 1, 2))
          for k in range(4)]
    same = [np.array([0, 0, 1])] * 4
    renumbered = [np.array([0, 0, 1]), np.array([5, 5, 2]), np.array([1, 1, 0]),
                  np.array([0, 0, 1])]
    times = np.array([0.0, 20.0, 40.0, 60.0])
    assert flicker_per_minute(fr, same, times) == 0.0
    assert flicker_per_minute(fr, renumbered, times) == 0.0  # numbering does not count
    moved = [np.array([0, 0, 1]), np.array([0, 1, 1]), np.array([0, 1, 1]),
             np.array([0, 1, 1])]
    # b leaves a for c at 20 s: a, b and c each change once, over 3 people x 1 minute
    assert flicker_per_minute(fr, moved, times) == pytest.approx(1.0)


HEADER = "frame,person,x,y,theta\n"


def test_csv_with_a_byte_order_mark_is_read(tmp_path):
    from ompl_social.experiments.evaluation import read_frames

    f = tmp_path / "bom.csv"
    f.write_bytes(("\ufeff" + HEADER + "0,a,0,0,0\n0,b,1,0,3.14\n").encode("utf-8"))
    frames, _, columns = read_frames(f)
    assert columns[0] == "frame" and len(frames) == 1 and frames[0].ids == ("a", "b")


@pytest.mark.parametrize("make, needle", [
    (lambda p: p.mkdir(), "is a folder"),
    (lambda p: p.write_bytes(HEADER.encode() + b"0,a,0,0,\xff\n"), "not UTF-8"),
    (lambda p: p.write_text(HEADER + "0,a,0,0," + "9" * 200_000 + "\n"), "not a valid CSV row"),
])
def test_unreadable_csv_is_one_data_error(tmp_path, make, needle):
    from ompl_social.errors import DataError
    from ompl_social.experiments.evaluation import read_frames

    f = tmp_path / "bad.csv"
    make(f)
    with pytest.raises(DataError, match=needle) as exc:
        read_frames(f)
    assert str(exc.value).startswith(str(f)) and "\n" not in str(exc.value)


@pytest.mark.parametrize("unit", [float("inf"), float("nan"), 1e300, 0.0, -1.0])
def test_a_bad_frame_time_names_the_option_and_the_range(unit):
    f = Frame("1", ("a",), np.zeros((1, 3)), None, None, (0,))
    for fn in (estimate_velocities, frame_times):
        with pytest.raises(DataError, match=r"\(--frame-time\) must be a number in \(0, 3600\] s"):
            fn([f], unit)


def test_frame_ids_that_overflow_in_seconds_are_refused():
    f = Frame("1e306", ("a",), np.zeros((1, 3)), None, None, (0,))
    with pytest.raises(DataError, match="overflow: a frame id of 1e"):
        frame_times([f], 3600.0)
