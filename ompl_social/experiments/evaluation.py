"""Reading labelled recordings and scoring group detection (GCFF criterion).

References
----------
Setti et al., "F-formation detection: individuating free-standing conversational groups in
images", PLoS ONE 2015 (the tolerant match |D & G| / max(|D|, |G|) >= T, T = 2/3 or 1).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ompl_social.errors import DataError
from ompl_social.inputs import read_text
from ompl_social.scene.fields import quote
from ompl_social.scene.scenario import MAX_PEOPLE

__all__ = ["Frame", "read_frames", "write_predictions", "GroupScore", "score_frames",
           "match_groups", "SizeScore", "score_by_size", "SIZE_BINS", "estimate_velocities",
           "frame_times", "epoch_unit", "EPOCH_RANGE", "flicker_per_minute"]


@dataclass(frozen=True)
class Frame:
    """One labelled frame: people's ids, poses (n, 3), velocities (n, 2) or None, groups."""

    frame: str
    ids: tuple[str, ...]
    poses: NDArray[np.float64]
    velocities: NDArray[np.float64] | None
    groups: NDArray[np.int64] | None
    rows: tuple[int, ...]  # row indices (0-based, data rows) in the source file


_REQUIRED = ("frame", "person", "x", "y", "theta")


#: Largest labelled CSV read (bytes): every row becomes a dict of strings (~1 kB), so
#: 16 MiB (~300 000 rows) is a few hundred MB; the labelled sets of data/ are < 1 MiB.
MAX_CSV_BYTES = 16 * 2**20


def _read_rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """Header and rows of a CSV file (UTF-8, with or without a byte-order mark)."""
    text = read_text(path, lambda why: DataError(f"{path}: {why}"), max_bytes=MAX_CSV_BYTES)
    reader = csv.DictReader(io.StringIO(text, newline=""))
    try:
        columns = list(reader.fieldnames or [])
        missing = [c for c in _REQUIRED if c not in columns]
        if missing:
            raise DataError(f"{path}:1: missing column(s) {', '.join(missing)}; expected "
                            "frame, person, x, y, theta[, vx, vy][, group]")
        rows = list(reader)
    except csv.Error as exc:  # e.g. a field longer than the csv module's limit
        raise DataError(f"{path}:{reader.line_num}: not a valid CSV row ({exc})") from None
    return columns, rows


def read_frames(path: str | Path) -> tuple[list[Frame], list[dict[str, str]], list[str]]:
    """Read a CSV of frames: frame, person, x, y, theta[, vx, vy][, group] (``data/README.md``).

    Returns
    -------
    frames : list of Frame
        In order of first appearance.
    rows : list of dict
        The raw rows, for writing predictions back.
    columns : list of str
        The header.

    Raises
    ------
    DataError
        Naming the file, line and column of the first bad value.
    """
    path = Path(path)
    columns, rows = _read_rows(path)
    has_v = "vx" in columns and "vy" in columns
    has_g = "group" in columns
    order: dict[str, list[int]] = {}
    for i, r in enumerate(rows):
        for col in ("frame", "person"):
            if not (r[col] or "").strip():
                raise DataError(f"{path}:{i + 2}: column {col!r}: expected a value, got an "
                                "empty field")
        order.setdefault(r["frame"], []).append(i)
    num_cols = ["x", "y", "theta"] + (["vx", "vy"] if has_v else [])
    frames = []
    for fid, idx in order.items():
        if len(idx) > MAX_PEOPLE:  # refused before anything of its size is allocated
            raise DataError(f"{path}:{idx[0] + 2}: frame {fid!r} has {len(idx)} people; at "
                            f"most {MAX_PEOPLE} are accepted (grouping pairs everyone with "
                            "everyone)")
        vals = np.empty((len(idx), len(num_cols)))
        groups = np.empty(len(idx), dtype=np.int64) if has_g else None
        for k, i in enumerate(idx):
            vals[k] = [_number(path, i, col, rows[i][col]) for col in num_cols]
            if groups is not None:
                groups[k] = _label(path, i, rows[i]["group"])
        ids = tuple(rows[i]["person"] for i in idx)
        if len(set(ids)) != len(ids):
            raise DataError(f"{path}: frame {fid}: duplicate person id")
        frames.append(Frame(fid, ids, vals[:, :3], vals[:, 3:5] if has_v else None, groups,
                            tuple(idx)))
    return frames, rows, columns


#: Largest magnitude of a number in a labelled CSV (m, rad, m/s): beyond it the file's
#: unit or parsing is wrong (the recordings' readers use the same bound).
MAX_VALUE = 1e5


def _number(path: Path, i: int, col: str, text: str | None) -> float:
    """The float in row ``i`` (0-based data row), column ``col``."""
    try:
        v = float(text)  # type: ignore[arg-type]  # None (a short row) is a TypeError
    except (TypeError, ValueError):
        raise DataError(f"{path}:{i + 2}: column {col!r}: expected a number, got "
                        f"{quote(text)}") from None
    if not math.isfinite(v):
        raise DataError(f"{path}:{i + 2}: column {col!r}: value is not finite "
                        f"({quote(text)}); expected a number")
    if abs(v) > MAX_VALUE:
        raise DataError(f"{path}:{i + 2}: column {col!r}: expected a number of magnitude "
                        f"<= {MAX_VALUE:g}, got {quote(text)}")
    return v


def _label(path: Path, i: int, text: str | None) -> int:
    """The group label in row ``i``: an integer that fits 64 bits."""
    try:
        v = int(text)  # type: ignore[arg-type]
        if abs(v) >= 2**63:
            raise OverflowError
    except (TypeError, ValueError, OverflowError):
        raise DataError(f"{path}:{i + 2}: column 'group': expected an integer, got "
                        f"{quote(text)}") from None
    return v


def write_predictions(path: str | Path, rows: list[dict[str, str]], columns: list[str],
                      frames: Sequence[Frame], predicted: Sequence[NDArray[np.int64]]) -> None:
    """Write the rows back with a ``predicted`` column (group label within the frame)."""
    out_cols = [c for c in columns if c != "predicted"] + ["predicted"]
    pred_by_row: dict[int, int] = {}
    for fr, lab in zip(frames, predicted, strict=True):
        for i, g in zip(fr.rows, lab, strict=True):
            pred_by_row[i] = int(g)
    from ompl_social.outputs import replacing

    with replacing(path, suffix=".part.csv") as tmp, \
            tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=out_cols, extrasaction="ignore")
        w.writeheader()
        for i, r in enumerate(rows):
            w.writerow({**r, "predicted": pred_by_row[i]})


def _groups_of(labels: NDArray[np.int64]) -> list[frozenset[int]]:
    """Non-singleton groups as sets of member indices."""
    out = []
    for g in np.unique(labels):
        members = frozenset(np.flatnonzero(labels == g).tolist())
        if len(members) > 1:
            out.append(members)
    return out


def match_groups(
    detected: Iterable[frozenset[int]], truth: Iterable[frozenset[int]], t: float
) -> tuple[int, int, int]:
    """Count (TP, FP, FN) with the tolerant match |D & G| / max(|D|, |G|) >= t.

    For t > 1/2 a detected group can match at most one true group, so greedy matching is
    exact.

    Examples
    --------
    A trio found for a true pair matches at T = 2/3 (2 of 3 members), not at T = 1:

    >>> match_groups([frozenset({0, 1, 2})], [frozenset({0, 1})], 2 / 3)
    (1, 0, 0)
    >>> match_groups([frozenset({0, 1, 2})], [frozenset({0, 1})], 1.0)
    (0, 1, 1)
    """
    det = list(detected)
    tru = list(truth)
    tp = len(_matches(det, tru, t))
    return tp, len(det) - tp, len(tru) - tp


def _matches(det: Sequence[frozenset[int]], tru: Sequence[frozenset[int]],
             t: float) -> list[tuple[int, int]]:
    """Matched (detected index, true index) pairs, greedy (exact for t > 1/2)."""
    used = [False] * len(tru)
    out = []
    for i, d in enumerate(det):
        for k, g in enumerate(tru):
            if not used[k] and len(d & g) / max(len(d), len(g)) >= t - 1e-12:
                used[k] = True
                out.append((i, k))
                break
    return out


@dataclass(frozen=True)
class GroupScore:
    """Group detection scores at one tolerance T.

    ``precision``, ``recall``, ``f1`` are the GCFF frame-averaged figures; ``micro_*``
    sum TP, FP and FN over frames first.
    """

    t: float
    precision: float
    recall: float
    f1: float
    micro_precision: float
    micro_recall: float
    micro_f1: float
    tp: int
    fp: int
    fn: int
    frames: int


def _f1(p: float, r: float) -> float:
    return 0.0 if p + r == 0 else 2 * p * r / (p + r)


def score_frames(
    truth: Sequence[NDArray[np.int64]],
    predicted: Sequence[NDArray[np.int64]],
    t: float = 2 / 3,
    *,
    size_filter: Callable[[int], bool] | None = None,
) -> GroupScore:
    """Score predicted against true labels over frames (GCFF conventions, data/README.md).

    Per frame: P = TP / detections, R = TP / true groups; no detections and no truth gives
    P = R = 1; none detected gives P = 1, R = 0; nothing true gives P = 0, R = 1.
    ``size_filter`` keeps only groups whose size passes it (for per-size breakdowns; the
    filter applies to true groups, and detections are matched against those only).

    Examples
    --------
    Two frames: the first pair found exactly, then a pair missed (nothing detected).

    >>> import numpy as np
    >>> s = score_frames([np.array([0, 0, 1]), np.array([0, 0])],
    ...                  [np.array([5, 5, 6]), np.array([0, 1])])
    >>> s.precision, s.recall, s.tp, s.fn, s.micro_recall
    (1.0, 0.5, 1, 1, 0.5)
    """
    ps, rs = [], []
    tp_s = fp_s = fn_s = 0
    for tl, pl in zip(truth, predicted, strict=True):
        tg = _groups_of(np.asarray(tl))
        dg = _groups_of(np.asarray(pl))
        if size_filter is not None:
            tg = [g for g in tg if size_filter(len(g))]
            dg = [d for d in dg if size_filter(len(d))]
        tp, fp, fn = match_groups(dg, tg, t)
        tp_s, fp_s, fn_s = tp_s + tp, fp_s + fp, fn_s + fn
        if not dg and not tg:
            p, r = 1.0, 1.0
        elif not dg:
            p, r = 1.0, 0.0
        elif not tg:
            p, r = 0.0, 1.0
        else:
            p, r = tp / len(dg), tp / len(tg)
        ps.append(p)
        rs.append(r)
    p_avg = float(np.mean(ps)) if ps else 0.0
    r_avg = float(np.mean(rs)) if rs else 0.0
    mp = tp_s / (tp_s + fp_s) if tp_s + fp_s else 0.0
    mr = tp_s / (tp_s + fn_s) if tp_s + fn_s else 0.0
    return GroupScore(t, p_avg, r_avg, _f1(p_avg, r_avg), mp, mr, _f1(mp, mr), tp_s, fp_s,
                      fn_s, len(ps))


#: Group-size bins of :func:`score_by_size`: (label, smallest size, largest size or None).
SIZE_BINS: tuple[tuple[str, int, int | None], ...] = (("2", 2, 2), ("3", 3, 3), ("4+", 4, None))


@dataclass(frozen=True)
class SizeScore:
    """Scores of one group-size bin (micro: summed over frames).

    ``recall`` = matched true groups of this size / true groups of this size;
    ``precision`` = matched detections of this size / detections of this size. Matching is
    done once per frame over all groups, so a detected trio that matches a true pair at
    T = 2/3 counts for the pair's recall and the trio's precision.
    """

    label: str
    n_true: int
    n_detected: int
    recall: float
    precision: float


def score_by_size(
    truth: Sequence[NDArray[np.int64]],
    predicted: Sequence[NDArray[np.int64]],
    t: float = 2 / 3,
    bins: Sequence[tuple[str, int, int | None]] = SIZE_BINS,
) -> list[SizeScore]:
    """Per-group-size recall and precision (see :class:`SizeScore`), one entry per bin.

    A bin with no groups reports ``nan`` for the undefined ratio.
    """
    def bin_of(size: int) -> int | None:
        for k, (_, lo, hi) in enumerate(bins):
            if size >= lo and (hi is None or size <= hi):
                return k
        return None

    n_true = [0] * len(bins)
    n_det = [0] * len(bins)
    hit_true = [0] * len(bins)
    hit_det = [0] * len(bins)
    for tl, pl in zip(truth, predicted, strict=True):
        tg = _groups_of(np.asarray(tl))
        dg = _groups_of(np.asarray(pl))
        for g in tg:
            if (b := bin_of(len(g))) is not None:
                n_true[b] += 1
        for d in dg:
            if (b := bin_of(len(d))) is not None:
                n_det[b] += 1
        for i, k in _matches(dg, tg, t):
            if (b := bin_of(len(tg[k]))) is not None:
                hit_true[b] += 1
            if (b := bin_of(len(dg[i]))) is not None:
                hit_det[b] += 1
    return [SizeScore(label, n_true[k], n_det[k],
                      hit_true[k] / n_true[k] if n_true[k] else float("nan"),
                      hit_det[k] / n_det[k] if n_det[k] else float("nan"))
            for k, (label, _, _) in enumerate(bins)]


#: Largest seconds per frame-id unit (``--frame-time``): an hour per unit; recordings
#: use 1e-6 (microsecond stamps) to 0.4 (2.5 fps frame numbers).
MAX_FRAME_TIME = 3600.0


def _times(stamps: NDArray[np.float64], seconds_per_unit: float) -> NDArray[np.float64]:
    """Frame-id stamps in seconds; the unit in (0, :data:`MAX_FRAME_TIME`], the times finite."""
    if not (isinstance(seconds_per_unit, (int, float, np.floating))
            and 0 < seconds_per_unit <= MAX_FRAME_TIME):
        raise DataError("the seconds per frame-id unit (--frame-time) must be a number in "
                        f"(0, {MAX_FRAME_TIME:g}] s, got {quote(seconds_per_unit)}")
    with np.errstate(over="ignore", invalid="ignore"):
        times: NDArray[np.float64] = stamps * seconds_per_unit
    if not np.all(np.isfinite(times)):
        raise DataError("frame ids times the seconds per frame-id unit (--frame-time) "
                        f"overflow: a frame id of {quote(float(np.max(np.abs(stamps))))}")
    return times


def estimate_velocities(frames: Sequence[Frame], seconds_per_unit: float) -> list[Frame]:
    """Frames with velocities estimated by finite differences of consecutive frames.

    Person ids link the frames; frame ids must be numbers, ``seconds_per_unit`` converts
    their differences to seconds (e.g. 1e-6 for microsecond time stamps, 0.04 for frame
    numbers at 25 Hz). Each person's velocity is the central difference between the
    previous and next frame they appear in (one-sided at either end); a person seen in one
    frame only gets zero velocity (static). Frames are taken in order of their time stamp.

    Raises
    ------
    DataError
        When a frame id is not a number or two frames share a time stamp.
    """
    try:
        stamps = np.array([float(f.frame) for f in frames])
    except ValueError:
        raise DataError("frame ids must be numbers to estimate velocities") from None
    times = _times(stamps, seconds_per_unit)
    track: dict[str, list[tuple[float, int, int]]] = {}
    for fi in np.argsort(stamps, kind="stable"):
        for k, pid in enumerate(frames[fi].ids):
            track.setdefault(pid, []).append((float(times[fi]), int(fi), k))
    vel = [np.zeros((len(f.ids), 2)) for f in frames]
    for obs in track.values():
        if len(obs) < 2:
            continue
        tt = np.array([o[0] for o in obs])
        if np.any(np.diff(tt) <= 0):
            raise DataError("two frames share a time stamp; cannot estimate velocities")
        xy = np.array([frames[fi].poses[k, :2] for _, fi, k in obs])
        v = np.gradient(xy, tt, axis=0, edge_order=1)
        for (_, fi, k), vk in zip(obs, v, strict=True):
            vel[fi][k] = vk
    return [Frame(f.frame, f.ids, f.poses, v, f.groups, f.rows)
            for f, v in zip(frames, vel, strict=True)]


#: UNIX times of 2000-01-01 and 2100-01-01 (s): frame ids between these, times 10^0, 10^3,
#: 10^6 or 10^9, are time stamps in s, ms, us or ns.
EPOCH_RANGE = (946684800.0, 4102444800.0)


def epoch_unit(stamps: NDArray[np.float64]) -> float | None:
    """Seconds per unit of frame ids that are UNIX time stamps (every id a date between
    2000 and 2100 in s, ms, us or ns), else None.

    >>> epoch_unit(np.array([1275403283290866.0, 1275403288295808.0]))  # microseconds
    1e-06
    >>> epoch_unit(np.array([0.0, 1.0, 2.0])) is None  # frame numbers
    True
    """
    if len(stamps) == 0:
        return None
    lo, hi = float(np.min(stamps)), float(np.max(stamps))
    for unit in (1.0, 1e-3, 1e-6, 1e-9):
        if EPOCH_RANGE[0] <= lo * unit and hi * unit <= EPOCH_RANGE[1]:
            return unit
    return None


def frame_times(frames: Sequence[Frame],
                seconds_per_unit: float | None = None) -> NDArray[np.float64]:
    """Time (s) of every frame from its numeric id.

    ``seconds_per_unit`` converts frame-id differences to seconds; without it, frame ids
    that are UNIX time stamps (:func:`epoch_unit`) are read as such, and otherwise frames
    with velocities infer the unit from the data: the median over people seen in
    consecutive frames of distance travelled / (speed x frame-id difference).

    Raises
    ------
    DataError
        Frame ids that are not numbers, or no way to infer the unit.
    """
    try:
        stamps = np.array([float(f.frame) for f in frames])
    except ValueError:
        raise DataError("frame ids must be numbers to give frames a time") from None
    if seconds_per_unit is not None:
        return _times(stamps, seconds_per_unit)
    unit = epoch_unit(stamps)
    if unit is not None:
        return _times(stamps, unit)
    ratios = []
    last: dict[str, tuple[float, NDArray[np.float64], NDArray[np.float64]]] = {}
    for fi in np.argsort(stamps, kind="stable"):
        f = frames[fi]
        if f.velocities is None:
            raise DataError("frames have no velocities; give the seconds per frame-id unit "
                            "(--frame-time)")
        for k, pid in enumerate(f.ids):
            if pid in last:
                s0, p0, v0 = last[pid]
                speed = 0.5 * (np.hypot(*v0) + np.hypot(*f.velocities[k]))
                if speed > 0.5 and stamps[fi] > s0:
                    moved = float(np.hypot(*(f.poses[k, :2] - p0)))
                    ratios.append(moved / (speed * (stamps[fi] - s0)))
            last[pid] = (float(stamps[fi]), f.poses[k, :2], f.velocities[k])
    if not ratios:
        raise DataError("cannot infer the time of the frames; give the seconds per frame-id "
                        "unit (--frame-time)")
    return stamps * float(np.median(ratios))


def flicker_per_minute(frames: Sequence[Frame], predicted: Sequence[NDArray[np.int64]],
                       times: NDArray[np.float64]) -> float:
    """Label flicker: changes of a person's set of fellow group members per person-minute.

    Between two consecutive frames in which a person appears, a change is counted when the
    set of ids in their group differs; the total is divided by the summed time (min) over
    those intervals. Independent of how the labels are numbered.

    Examples
    --------
    >>> import numpy as np
    >>> fr = [Frame(str(k), ("a", "b"), np.zeros((2, 3)), None, None, (0, 1)) for k in range(3)]
    >>> flicker_per_minute(fr, [np.array([0, 0]), np.array([0, 1]), np.array([0, 1])],
    ...                    np.array([0.0, 30.0, 60.0]))
    1.0
    """
    order = np.argsort(times, kind="stable")
    mates: dict[str, tuple[float, frozenset[str]]] = {}
    changes = 0
    minutes = 0.0
    for fi in order:
        f, lab = frames[fi], np.asarray(predicted[fi])
        groups: dict[int, list[str]] = {}
        for pid, g in zip(f.ids, lab.tolist(), strict=True):
            groups.setdefault(g, []).append(pid)
        for pid, g in zip(f.ids, lab.tolist(), strict=True):
            now = frozenset(groups[g]) - {pid}
            if pid in mates:
                t0, before = mates[pid]
                minutes += (times[fi] - t0) / 60.0
                changes += now != before
            mates[pid] = (float(times[fi]), now)
    return float(changes / minutes) if minutes > 0 else 0.0
