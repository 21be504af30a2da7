"""Leave-one-file-out check of the F-formation constants on the repository's recordings.

Run: ``python benchmarks/grouping_lofo.py [--method auto|tracks] [--quick] [--workers N]``.

Every setting of a grid over :class:`~ompl_social.model.fformation.FFormationParams` is
scored once on every file (cached in memory); then, for each file in turn, the setting
with the best mean score on the *other* files is picked and scored on the held-out one,
beside the literature default (docs/grouping.md, "Leave-one-file-out"). The held-out
file's scores never enter the pick (tests/test_grouping_lofo.py checks it).

* Files and scores (GCFF criterion, T = 2/3, ``ompl_social.experiments.evaluation``):
  data/cocktail_party.csv by frame-averaged GCFF F1 (most of its frames hold groups);
  data/eth_ucy_zara01.csv and data/eth_ucy_seq_hotel.csv by micro F1 (frames without
  groups would inflate a frame average).
* Methods: ``auto`` (default), ``cluster_groups`` per frame with the file's vx, vy
  (Cocktail Party has none: everyone is standing, so everyone goes to the F-formation
  detector); ``tracks``, a ``GroupTracker`` fed the frames in time order, times from
  ``frame_times`` (street files: inferred from vx, vy; Cocktail Party: ``--frame-time
  1e-6`` as in docs/grouping.md, which also estimates velocities from the frames).
* Default: :class:`FFormationParams` () itself (:func:`library_default`), so the check
  never drifts from the library.
* Grid: stride D default -/+ 0.1 m (0.4 / 0.5 / 0.6 m), radius_sd s_r 0.3 / 0.4 / 0.5 m,
  angle_sd s_phi 30 / 45 / 60 deg, group_cost G 4.61 / 5.99 / 9.21 (chi-square, 2 dof,
  90 / 95 / 99 %), spacing s 0 / 0.7 / 0.84 / 1.0 m: 324 settings. ``--quick``: the
  default and one other value of each (D default + 0.1 m; 32 settings), for a smoke run.
  A default off the other axes is refused (exit 2).
* Ties (scores equal to 1e-9) go to the setting nearest the default, counted in grid
  steps (the sum over constants of |index of its value - index of the default's value|),
  then to the first in grid order.

Prints Markdown tables (LOFO; the default's rank by worst-file score; each file fitted
alone; one constant at a time around the default), the machine line (cores, Python,
load average) and the wall time; ``--csv FILE`` also writes every setting's scores.
Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import datetime
import math
import multiprocessing
import os
import platform
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ompl_social.errors import OmplSocialError
from ompl_social.experiments.calibration import predict_frames
from ompl_social.experiments.evaluation import (
    Frame,
    estimate_velocities,
    frame_times,
    read_frames,
    score_frames,
)
from ompl_social.model.fformation import FFormationParams
from ompl_social.model.params import SocialParams
from ompl_social.outputs import Outputs, write_text
from ompl_social.ranges import Parser, integer

DATA = Path(__file__).resolve().parent.parent / "data"

#: (file in data/, short name, objective)
FILES = (("cocktail_party.csv", "party", "gcff"),
         ("eth_ucy_zara01.csv", "zara01", "micro"),
         ("eth_ucy_seq_hotel.csv", "seq_hotel", "micro"))

#: Cocktail Party's frame ids are microsecond stamps (docs/grouping.md's commands)
PARTY_FRAME_TIME = 1e-6
TIE = 1e-9


class Setting(NamedTuple):
    """One point of the grid, in the units of the docs (metres, degrees)."""

    stride: float
    radius_sd: float
    angle_deg: float
    group_cost: float
    spacing: float

    def params(self) -> FFormationParams:
        """The :class:`FFormationParams` of this setting (angle in radians)."""
        return FFormationParams(stride=self.stride, radius_sd=self.radius_sd,
                                angle_sd=math.radians(self.angle_deg),
                                group_cost=self.group_cost, spacing=self.spacing)

    def label(self) -> str:
        return (f"{self.stride:g} m, {self.radius_sd:g} m, {self.angle_deg:g} deg, "
                f"{self.group_cost:g}, {self.spacing:g} m")


FIELDS = Setting._fields
SYMBOL = {"stride": "D", "radius_sd": "s_r", "angle_deg": "s_phi", "group_cost": "G",
          "spacing": "s"}
UNIT = {"stride": " m", "radius_sd": " m", "angle_deg": " deg", "group_cost": "",
        "spacing": " m"}


def library_default() -> Setting:
    """The detector's own default, :class:`FFormationParams` (), in the grid's units."""
    prm = FFormationParams()
    return Setting(stride=prm.stride, radius_sd=prm.radius_sd,
                   angle_deg=round(math.degrees(prm.angle_sd), 9),
                   group_cost=prm.group_cost, spacing=prm.spacing)


def _around(centre: float, step: float, n: int) -> tuple[float, ...]:
    """``centre`` and its ``n`` neighbours ``step`` apart on each side (rounded to mm)."""
    return tuple(round(centre + k * step, 3) for k in range(-n, n + 1))


DEFAULT = library_default()
FULL_GRID: dict[str, tuple[float, ...]] = {
    "stride": _around(DEFAULT.stride, 0.1, 1),
    "radius_sd": (0.3, 0.4, 0.5),
    "angle_deg": (30.0, 45.0, 60.0),
    "group_cost": (4.61, 5.99, 9.21),
    "spacing": (0.0, 0.7, 0.84, 1.0),
}
QUICK_GRID: dict[str, tuple[float, ...]] = {
    "stride": _around(DEFAULT.stride, 0.1, 1)[1:],
    "radius_sd": (0.4, 0.5),
    "angle_deg": (45.0, 60.0),
    "group_cost": (5.99, 9.21),
    "spacing": (0.0, 0.84),
}

Grid = Mapping[str, Sequence[float]]
Scores = dict[Setting, tuple[float, ...]]


@dataclass(frozen=True)
class Dataset:
    """A recording to score on: frames, objective ("gcff" or "micro"), frame times."""

    name: str
    frames: Sequence[Frame]
    objective: str
    times: NDArray[np.float64] | None = None


# --- the grid --------------------------------------------------------------------------

def settings_of(grid: Grid) -> list[Setting]:
    """Every combination of the grid's values, in grid order."""
    return [Setting(*vals) for vals in product(*(grid[f] for f in FIELDS))]


def steps_from(setting: Setting, default: Setting, grid: Grid) -> int:
    """Distance to the default in grid steps: sum of |index - default's index|."""
    return sum(abs(list(grid[f]).index(getattr(setting, f))
                   - list(grid[f]).index(getattr(default, f))) for f in FIELDS)


def off_grid(grid: Grid, default: Setting) -> list[str]:
    """The constants whose default value is not on the grid (the rankings need it on)."""
    return [f for f in FIELDS if getattr(default, f) not in grid[f]]


def one_at_a_time(grid: Grid, default: Setting) -> list[tuple[str, Setting]]:
    """The default with one constant moved to each of its other values."""
    return [(f, default._replace(**{f: v})) for f in FIELDS for v in grid[f]
            if v != getattr(default, f)]


# --- scoring ---------------------------------------------------------------------------

def load_datasets(method: str, data: Path = DATA) -> list[Dataset]:
    """The three recordings of :data:`FILES`, with frame times for ``tracks``."""
    out = []
    for fname, name, objective in FILES:
        frames, _, _ = read_frames(data / fname)
        times = None
        if method == "tracks":
            unit = PARTY_FRAME_TIME if frames[0].velocities is None else None
            if unit is not None:
                frames = estimate_velocities(frames, unit)
            times = frame_times(frames, unit)
        out.append(Dataset(name, frames, objective, times))
    return out


def predict(ds: Dataset, setting: Setting, method: str) -> list[NDArray[np.int64]]:
    """Labels of every frame of ``ds`` with the F-formation constants of ``setting``."""
    if method == "tracks" and ds.times is None:
        raise ValueError(f"{ds.name}: method 'tracks' needs frame times")
    return predict_frames(ds.frames, SocialParams(), method, ds.times,
                          fformation=setting.params())


def score(ds: Dataset, setting: Setting, method: str) -> float:
    """GCFF F1 or micro F1 (T = 2/3) of ``setting`` on ``ds``."""
    truth = [f.groups for f in ds.frames if f.groups is not None]
    if len(truth) != len(ds.frames):
        raise ValueError(f"{ds.name}: every frame needs its true groups")
    s = score_frames(truth, predict(ds, setting, method), 2 / 3)
    return float(s.micro_f1 if ds.objective == "micro" else s.f1)


_WORKER: tuple[list[Dataset], str] | None = None


def _init_worker(method: str) -> None:
    global _WORKER
    _WORKER = (load_datasets(method), method)


def _score_in_worker(setting: Setting) -> tuple[Setting, tuple[float, ...]]:
    assert _WORKER is not None
    datasets, method = _WORKER
    return setting, tuple(score(ds, setting, method) for ds in datasets)


def score_grid(datasets: Sequence[Dataset], settings: Sequence[Setting], method: str,
               workers: int = 1,
               progress: Callable[[int, int], None] | None = None) -> Scores:
    """Score every setting on every dataset once: {setting: (score per dataset)}.

    With ``workers`` > 1 the settings are spread over processes that read the files of
    :data:`FILES` themselves (``datasets`` is then only used with ``workers`` = 1)."""
    out: Scores = {}
    if workers <= 1:
        for i, st in enumerate(settings):
            out[st] = tuple(score(ds, st, method) for ds in datasets)
            if progress:
                progress(i + 1, len(settings))
        return out
    with multiprocessing.get_context("spawn").Pool(workers, _init_worker, (method,)) as pool:
        for i, (st, vals) in enumerate(pool.imap_unordered(_score_in_worker, settings)):
            out[st] = vals
            if progress:
                progress(i + 1, len(settings))
    return {st: out[st] for st in settings}


# --- selection -------------------------------------------------------------------------

def pick(scores: Scores, train: Sequence[int], default: Setting, grid: Grid) -> Setting:
    """The setting with the best mean score over the files ``train`` (indices); ties
    (within 1e-9) go to the fewest grid steps from the default, then grid order."""
    order = list(scores)
    best = max(float(np.mean([scores[s][i] for i in train])) for s in order)
    tied = [s for s in order if float(np.mean([scores[s][i] for i in train])) >= best - TIE]
    return min(tied, key=lambda s: (steps_from(s, default, grid), order.index(s)))


@dataclass(frozen=True)
class LofoRow:
    held_out: int
    picked: Setting
    train: tuple[int, ...]
    train_scores: tuple[float, ...]
    held_out_score: float
    default_score: float


def leave_one_out(scores: Scores, n_files: int, default: Setting, grid: Grid) -> list[LofoRow]:
    """For each file: the setting picked on the others and its scores."""
    rows = []
    for k in range(n_files):
        train = tuple(i for i in range(n_files) if i != k)
        st = pick(scores, train, default, grid)
        rows.append(LofoRow(k, st, train, tuple(scores[st][i] for i in train),
                            scores[st][k], scores[default][k]))
    return rows


def dominating(scores: Scores, setting: Setting) -> list[Setting]:
    """Settings scoring at least ``setting``'s on every file and more on one (by > 1e-9)."""
    ref = np.array(scores[setting])
    return [s for s, v in scores.items()
            if np.all(np.array(v) >= ref - TIE) and np.any(np.array(v) > ref + TIE)]


def scores_csv(scores: Scores, names: Sequence[str]) -> str:
    """Every setting's scores, one row each (D, s_r, s_phi in degrees, G, s, files)."""
    rows = [",".join([*FIELDS, *names])]
    rows += [",".join([*(f"{x:g}" for x in s), *(f"{v:.6f}" for v in vals)])
             for s, vals in scores.items()]
    return "\n".join(rows) + "\n"


def worst_rank(scores: Scores, setting: Setting) -> tuple[int, int]:
    """(rank, number of settings) of ``setting`` by its worst-file score; rank 1 is best
    and equal scores (within 1e-9) share the best rank."""
    worst = {s: min(v) for s, v in scores.items()}
    return 1 + sum(w > worst[setting] + TIE for w in worst.values()), len(worst)


# --- output ----------------------------------------------------------------------------

def _fmt(vals: Iterable[float]) -> str:
    return " / ".join(f"{v:.3f}" for v in vals)


def lofo_table(rows: Sequence[LofoRow], names: Sequence[str], default: Setting) -> str:
    head = ("| held out | setting picked on the others (D, s_r, s_phi, G, s) | their scores "
            f"| held-out score | default ({default.label()}) |")
    lines = [head, "|---|---|---|---|---|"]
    for r in rows:
        pairs = zip(r.train, r.train_scores, strict=True)
        theirs = ", ".join(f"{names[i]} {v:.3f}" for i, v in pairs)
        lines.append(f"| {names[r.held_out]} | {r.picked.label()} | {theirs} | "
                     f"**{r.held_out_score:.3f}** | {r.default_score:.3f} |")
    return "\n".join(lines)


def ranking_table(scores: Scores, names: Sequence[str], default: Setting, top: int = 5) -> str:
    """The default's rank by worst-file score, and the best few settings by it."""
    rank, n = worst_rank(scores, default)
    tied = sum(abs(min(v) - min(scores[default])) <= TIE for v in scores.values()) - 1
    best = sorted(scores, key=lambda s: (-min(scores[s]), -float(np.mean(scores[s]))))[:top]
    lines = [f"Default's worst file {min(scores[default]):.3f} ({_fmt(scores[default])}): "
             f"rank {rank} of {n} settings by worst-file score (ties share the best rank; "
             f"{tied} other setting(s) tie with it). {len(dominating(scores, default))} "
             "setting(s) score at least the default's on every file and more on one.",
             "", f"| best worst-file settings (D, s_r, s_phi, G, s) | {' / '.join(names)} "
             "| worst | mean |", "|---|---|---|---|"]
    for s in best:
        mark = " (default)" if s == default else ""
        lines.append(f"| {s.label()}{mark} | {_fmt(scores[s])} | {min(scores[s]):.3f} "
                     f"| {float(np.mean(scores[s])):.3f} |")
    return "\n".join(lines)


def fitted_alone_table(scores: Scores, names: Sequence[str], default: Setting,
                       grid: Grid) -> str:
    """The best setting on each file alone (what fitting to one file gives) and its
    scores on all files."""
    lines = [f"| fitted on | setting (D, s_r, s_phi, G, s) | {' / '.join(names)} |",
             "|---|---|---|"]
    for k, name in enumerate(names):
        st = pick(scores, (k,), default, grid)
        lines.append(f"| {name} alone | {st.label()} | {_fmt(scores[st])} |")
    return "\n".join(lines)


def sensitivity_table(scores: Scores, names: Sequence[str], default: Setting,
                      grid: Grid) -> str:
    lines = [f"| constant | value | {' | '.join(names)} |", "|---|---|" + "---|" * len(names),
             f"| (default) | {default.label()} | "
             + " | ".join(f"{v:.3f}" for v in scores[default]) + " |"]
    for f, st in one_at_a_time(grid, default):
        lines.append(f"| {SYMBOL[f]} | {getattr(st, f):g}{UNIT[f]} | "
                     + " | ".join(f"{v:.3f}" for v in scores[st]) + " |")
    return "\n".join(lines)


def machine_line() -> str:
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    return (f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
            f"Python {platform.python_version()}, load average (1 / 5 / 15 min) {load}, "
            f"{datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}")


# --- command line ----------------------------------------------------------------------

def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = Parser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--method", choices=("auto", "tracks"), default="auto",
                    help="per-frame 'auto' (default) or the tracker 'tracks'")
    ap.add_argument("--quick", action="store_true",
                    help="2 values per constant (32 settings) instead of 324")
    ap.add_argument("--workers", type=integer(1, 64), default=1,
                    help="processes to spread the settings over (default 1)")
    ap.add_argument("--csv", metavar="SCORES.csv",
                    help="also write every setting's scores (one row per setting)")
    return ap.parse_args(argv)


def _progress(t0: float) -> Callable[[int, int], None]:
    def report(i: int, n: int) -> None:
        el = time.perf_counter() - t0
        print(f"# {i}/{n} settings, {el:.0f} s, about {el / i * (n - i):.0f} s left",
              file=sys.stderr, flush=True)
    return report


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    grid = QUICK_GRID if args.quick else FULL_GRID
    missing = off_grid(grid, DEFAULT)
    if missing:
        print(f"grouping_lofo: FFormationParams() default {DEFAULT.label()} is off the grid "
              f"for {', '.join(missing)}; accepted: a default on every axis", file=sys.stderr)
        return 2
    before = machine_line()
    t0 = time.perf_counter()
    try:
        Outputs([DATA / f for f, _, _ in FILES]).file("--csv", args.csv)
        datasets = load_datasets(args.method)
    except (OmplSocialError, OSError) as exc:
        print(f"grouping_lofo: {exc}", file=sys.stderr)
        return 2
    settings = settings_of(grid)
    scores = score_grid(datasets, settings, args.method, args.workers, _progress(t0))
    wall = time.perf_counter() - t0
    names = [ds.name for ds in datasets]
    cmd = "python benchmarks/grouping_lofo.py " + " ".join(sys.argv[1:] if argv is None
                                                           else argv)
    print(f"`{cmd.strip()}`: method {args.method}, {len(settings)} settings x "
          f"{len(datasets)} files; scores: party GCFF F1, zara01 and seq_hotel micro F1, "
          "T = 2/3\n")
    print(f"Machine at start: {before}")
    print(f"Machine at end:   {machine_line()}")
    print(f"Wall time {wall:.0f} s ({wall / len(settings):.2f} s per setting, "
          f"{args.workers} worker(s)).\n")
    print(lofo_table(leave_one_out(scores, len(datasets), DEFAULT, grid), names, DEFAULT))
    print()
    print(ranking_table(scores, names, DEFAULT))
    print()
    print(fitted_alone_table(scores, names, DEFAULT, grid))
    print()
    print(sensitivity_table(scores, names, DEFAULT, grid))
    if args.csv:
        try:
            write_text(args.csv, scores_csv(scores, names))
        except OmplSocialError as exc:
            print(f"grouping_lofo: {exc}", file=sys.stderr)
            return 2
        print(f"\nwrote {args.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
