"""Sweeps of whole cruises: the paper's Table II (motion-space radius x scenario) and
Table III (planner inside the cruise).

Each trial is one :func:`~ompl_social.cruising.cruise` with seed ``seed + trial``; trials run
in worker processes (``concurrent.futures.ProcessPoolExecutor``). A worker releases its
OMPL objects after every trial (the planner glue tears them down per query; the worker
also collects cycles before returning), so no "leaked instances" reach the console.

References
----------
Mu et al., Section III.B (Table II) and Section IV.C (Table III).
"""

from __future__ import annotations

import csv
import dataclasses
import gc
import io
import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_social.cruising import CruiseOptions

__all__ = [
    "TABLE2_SCENARIOS",
    "TABLE2_R_ROB",
    "TABLE3_PLANNERS",
    "Trial",
    "run_trials",
    "table2",
    "table3",
    "aggregate",
    "table2_markdown",
    "table3_markdown",
    "trials_csv",
]

#: The four social scenarios of Table II (n_Sta static, n_Dyna moving people).
TABLE2_SCENARIOS = ("sta6_dyn0", "sta10_dyn0", "sta6_dyn1", "sta6_dyn2")
#: The four motion-space radii of Table II (m).
TABLE2_R_ROB = (1.5, 1.9, 2.3, 2.7)
#: The planners compared in Table III.
TABLE3_PLANNERS = ("RRT", "RRTstar", "VMDRRTstar")


@dataclass(frozen=True)
class Trial:
    """One cruise of a sweep and its summary metrics."""

    scenario: str
    r_rob: float
    planner: str
    seed: int
    success: bool
    planning_time: float
    path_length: float
    vertices: int
    min_distance: float
    gaze_entries: int
    arrivals: int
    plans: int
    duration: float
    wall_time: float
    end_reason: str
    n_static: int
    n_moving: int


def _run_one(task: tuple[str, float, CruiseOptions]) -> Trial:
    """Worker: one cruise (top-level so it pickles)."""
    from ompl_social.cruising import cruise
    from ompl_social.scene.loader import load_scenario

    name, r_rob, opts = task
    sc = load_scenario(name)
    params = dataclasses.replace(sc.params, r_rob=float(r_rob))
    res = cruise(sc, params, opts)
    s = res.summary()
    moving = sum(p.moving for p in sc.people)
    trial = Trial(scenario=sc.name, r_rob=float(r_rob), planner=opts.planner, seed=opts.seed,
                  success=bool(s["success"]), planning_time=float(s["planning_time"]),
                  path_length=float(s["path_length"]), vertices=int(s["vertices"]),
                  min_distance=float(s["min_distance"]), gaze_entries=int(s["gaze_entries"]),
                  arrivals=int(s["arrivals"]), plans=int(s["plans"]),
                  duration=float(s["duration"]), wall_time=float(s["wall_time"]),
                  end_reason=str(s["end_reason"]), n_static=len(sc.people) - moving,
                  n_moving=moving)
    del res
    gc.collect()  # tear down whatever OMPL objects a reference cycle still holds
    return trial


def run_trials(tasks: Sequence[tuple[str, float, CruiseOptions]], workers: int = 1,
               progress: Callable[[int, int], None] | None = None) -> list[Trial]:
    """Run ``tasks`` (scenario, r_rob, options), in ``workers`` processes when > 1.

    Results come back in the order of ``tasks``. ``progress(done, total)`` is called after
    each trial.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    total = len(tasks)
    out: list[Trial | None] = [None] * total
    if workers == 1 or total <= 1:
        for i, t in enumerate(tasks):
            out[i] = _run_one(t)
            if progress:
                progress(i + 1, total)
        return [t for t in out if t is not None]
    import multiprocessing as mp

    ctx = mp.get_context("spawn")  # fresh interpreters: no OMPL state copied by fork
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = {ex.submit(_run_one, t): i for i, t in enumerate(tasks)}
        for done, fut in enumerate(as_completed(futs), 1):
            out[futs[fut]] = fut.result()
            if progress:
                progress(done, total)
    return [t for t in out if t is not None]


def table2(scenarios: Iterable[str] = TABLE2_SCENARIOS,
           r_robs: Iterable[float] = TABLE2_R_ROB, trials: int = 10,
           options: CruiseOptions | None = None, workers: int = 1,
           progress: Callable[[int, int], None] | None = None) -> list[Trial]:
    """Table II sweep: every scenario at every r_rob, ``trials`` seeds each."""
    opts = options or CruiseOptions()
    tasks = [(sc, float(r), dataclasses.replace(opts, seed=opts.seed + i))
             for r in r_robs for sc in scenarios for i in range(trials)]
    return run_trials(tasks, workers, progress)


def table3(scenario: str = "fig14", planners: Iterable[str] = TABLE3_PLANNERS,
           trials: int = 10, r_rob: float = 1.9, options: CruiseOptions | None = None,
           workers: int = 1, progress: Callable[[int, int], None] | None = None
           ) -> list[Trial]:
    """Table III sweep: the cruise on ``scenario`` with each planner, ``trials`` seeds."""
    opts = options or CruiseOptions()
    tasks = [(scenario, float(r_rob), dataclasses.replace(opts, planner=p, seed=opts.seed + i))
             for p in planners for i in range(trials)]
    return run_trials(tasks, workers, progress)


def aggregate(trials: Sequence[Trial], by: Sequence[str]) -> list[dict[str, Any]]:
    """Group ``trials`` by the fields ``by`` and compute the tables' statistics.

    Each row has the group keys, ``n``, ``successes``, ``time_mean`` / ``time_std``
    (planning time of a whole cruise, s), ``length_mean`` / ``length_std`` (m),
    ``nodes_mean`` / ``nodes_std`` (planner vertices summed over the cruise), ``wall_mean``
    (s per cruise, perception included) and ``min_distance`` (smallest over trials).
    """
    groups: dict[tuple[Any, ...], list[Trial]] = {}
    for t in trials:
        groups.setdefault(tuple(getattr(t, b) for b in by), []).append(t)
    rows = []
    for key, ts in groups.items():
        tm = np.array([t.planning_time for t in ts])
        ln = np.array([t.path_length for t in ts])
        nd = np.array([t.vertices for t in ts], dtype=float)
        rows.append({
            **dict(zip(by, key, strict=True)),
            "n": len(ts),
            "successes": sum(t.success for t in ts),
            "time_mean": float(tm.mean()), "time_std": float(tm.std(ddof=1)) if len(ts) > 1
            else 0.0,
            "time_median": float(np.median(tm)),
            "length_mean": float(ln.mean()),
            "length_std": float(ln.std(ddof=1)) if len(ts) > 1 else 0.0,
            "nodes_mean": float(nd.mean()),
            "nodes_std": float(nd.std(ddof=1)) if len(ts) > 1 else 0.0,
            "wall_mean": float(np.mean([t.wall_time for t in ts])),
            "min_distance": float(min(t.min_distance for t in ts)),
            "n_static": ts[0].n_static, "n_moving": ts[0].n_moving,
        })
    return rows


def _pm(mean: float, std: float, digits: int = 2) -> str:
    return f"{mean:.{digits}f}±{std:.{digits}f}"


def table2_markdown(trials: Sequence[Trial]) -> str:
    """Table II in the paper's layout: a block of four rows per r_rob, one column per
    scenario."""
    rows = aggregate(trials, ("r_rob", "scenario"))
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    radii = sorted({r["r_rob"] for r in rows})
    cell = {(r["r_rob"], r["scenario"]): r for r in rows}
    head = [f"n_Sta: {cell[(radii[0], s)]['n_static']}, n_Dyna: "
            f"{cell[(radii[0], s)]['n_moving']} ({s})" for s in scen]
    lines = ["| Robot motion space | | " + " | ".join(head) + " |",
             "|---|---|" + "---|" * len(scen)]
    for r in radii:
        cells = [cell.get((r, s)) for s in scen]

        def fmt(f: Callable[[dict[str, Any]], str], cs: list[dict[str, Any] | None] = cells) -> str:
            return " | ".join(f(c) if c else "-" for c in cs)

        lines.append(f"| r_rob = {r:g} m | Success Rate | "
                     + fmt(lambda c: f"{c['successes']}/{c['n']}") + " |")
        lines.append("| | Average Planning Time (s) | "
                     + fmt(lambda c: f"{c['time_mean']:.2f}") + " |")
        lines.append("| | Path Length (m) | "
                     + fmt(lambda c: _pm(c["length_mean"], c["length_std"])) + " |")
        lines.append("| | Average Node | " + fmt(lambda c: f"{c['nodes_mean']:.0f}") + " |")
        lines.append("| | Average Cruise Wall Time (s) | "
                     + fmt(lambda c: f"{c['wall_mean']:.1f}") + " |")
    return "\n".join(lines) + "\n"


def table3_markdown(trials: Sequence[Trial]) -> str:
    """Table III: one row per planner, mean ± std of time, path length and nodes."""
    rows = aggregate(trials, ("planner",))
    lines = ["| Algorithm | Success | Planning Time (s) | Path Length (m) | Node | "
             "Cruise Wall Time (s) |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['planner']} | {r['successes']}/{r['n']} | "
                     f"{_pm(r['time_mean'], r['time_std'])} | "
                     f"{_pm(r['length_mean'], r['length_std'])} | "
                     f"{_pm(r['nodes_mean'], r['nodes_std'], 0)} | {r['wall_mean']:.1f} |")
    return "\n".join(lines) + "\n"


def trials_csv(trials: Sequence[Trial]) -> str:
    """Every trial as CSV (one row per cruise)."""
    buf = io.StringIO()
    fields = [f.name for f in dataclasses.fields(Trial)]
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    for t in trials:
        d = dataclasses.asdict(t)
        d = {k: (round(v, 5) if isinstance(v, float) and math.isfinite(v) else v)
             for k, v in d.items()}
        w.writerow(d)
    return buf.getvalue()
