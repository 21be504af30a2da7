"""Throughput of VMD-RRT* against RRT* with OMPL's C++ path-length objective.

One run on one scene (``default``, robot to the farthest group's OOP), with the same
validity checker and motion validator, the same seed and the same time budget per solve:
the ratio of iterations per second, VMDRRTstar / RRTstar, against two RRT* set-ups:

* ``RRTstar, OMPL defaults``: ``og.RRTstar`` as OMPL configures it (k-nearest rewiring,
  range 0.2 x the map's diagonal), the comparison :data:`TARGET` refers to;
* ``RRTstar, same settings``: ``og.RRTstar`` given VMDRRTstar's own OMPL settings (range
  1.5 m, r-disc rewiring), the strictest comparison (VMDRRTstar runs InformedRRTstar inside,
  whose informed sampling and pruning cost iterations too);
* ``VMDRRTstar-uninformed`` against that RRTstar: the same algorithm, so the two differ
  only by the objective (the VMD cost, twice per neighbour since it is asymmetric, against
  C++ path length), and ``InformedRRTstar, same settings`` against VMDRRTstar.

The five planners are run in ``rounds`` rounds in alternating order (A B C, C B A, ...),
each solve with the full time budget, so that a change of the machine's load during the
run hits all of them alike; rates are pooled (all iterations over all solve time) and the
per-round ratios are reported too. Also the median time to a first solution from the robot
to the first group's OOP, and to the farthest group's OOP, over seeds. Speed is measured
here, never asserted in unit tests.
"""

from __future__ import annotations

import statistics
from typing import Any

__all__ = ["measure_throughput", "format_throughput", "TARGET", "TARGET_SAME"]

#: Target for VMDRRTstar's iterations/s over those of RRTstar with OMPL's defaults (and
#: C++ path-length objective).
TARGET = 0.5
#: Target over RRTstar given VMDRRTstar's own settings: reachable only with
#: the native backend (a Python objective is bounded near 0.4-0.6 there).
TARGET_SAME = 0.8


def measure_throughput(time: float = 2.0, seed: int = 0, first_seeds: int = 21,
                       scenario: str = "default", rounds: int = 3,
                       backend: str | None = None) -> dict[str, Any]:
    """Rates, ratios and first-solution times (module docstring); ``backend`` runs every
    planner's validity checker and motion validator, and VMD-RRT*'s objective, in C++
    ("native") or in Python ("python")."""
    from ompl import geometric as og

    from ompl_social.experiments.benchmark import bench_query
    from ompl_social.objectives.backend import resolve_backend
    from ompl_social.planning.planning_scene import PlanningScene
    from ompl_social.planning.query import plan_path
    from ompl_social.planning.registry import PLANNERS
    from ompl_social.planning.vmd_rrtstar import DEFAULT_RANGE
    from ompl_social.scene.loader import load_scenario

    query, scene = bench_query(scenario)
    backend = resolve_backend(backend)

    def same_settings(cls: Any) -> Any:
        def make(si: Any, _scene: Any, _opts: dict[str, Any]) -> Any:
            p = cls(si)
            p.setRange(DEFAULT_RANGE)
            p.setKNearest(False)
            return p
        return make

    names = {"vmd": "VMDRRTstar", "vmd_u": "VMDRRTstar-uninformed",
             "same": "_RRTstar-same-settings", "same_inf": "_InformedRRTstar-same-settings",
             "default": "RRTstar"}
    order = list(names)
    runs: dict[str, list[Any]] = {k: [] for k in names}
    PLANNERS[names["same"]] = same_settings(og.RRTstar)
    PLANNERS[names["same_inf"]] = same_settings(og.InformedRRTstar)
    try:
        for r in range(max(1, int(rounds))):
            for k in (order if r % 2 == 0 else order[::-1]):
                runs[k].append(plan_path(scene, query.start, query.goal, planner=names[k],
                                         time=time, seed=seed, backend=backend))
    finally:
        del PLANNERS[names["same"]], PLANNERS[names["same_inf"]]
    from ompl_social.scene.analysis import analyse_scene

    sc = load_scenario(scenario)
    an = analyse_scene(sc)
    first: dict[str, float] = {}
    for label, group in (("G1", 0), (f"G{query.group + 1}", query.group)):
        sc_g = PlanningScene.from_analysis(an, target=group, cost_grid=scene.cost_grid)
        ts = []
        for s in range(first_seeds):
            res = plan_path(sc_g, sc.robot_pose[:2], None, planner="VMDRRTstar", time=1.0,
                            seed=s, improve_time=0.0, backend=backend)
            ts.append(res.first_solution_time)
        first[label] = statistics.median(ts)
    rate = {k: sum(x.iterations for x in v) / sum(x.solve_time for x in v)
            for k, v in runs.items()}
    per_round = {k: [v.iterations / v.solve_time for v in vs] for k, vs in runs.items()}
    pairs = {"default": ("vmd", "default"), "same": ("vmd", "same"),
             "same_inf": ("vmd", "same_inf"), "uninformed": ("vmd_u", "same")}
    ratios = {c: [a / b for a, b in zip(per_round[x], per_round[y], strict=True)]
              for c, (x, y) in pairs.items()}
    return {"scenario": scenario, "query": query, "time": time, "seed": seed, "backend": backend,
            "rounds": len(runs["vmd"]), "rate": rate, "per_round": per_round,
            "ratio_same": rate["vmd"] / rate["same"],
            "ratio_default": rate["vmd"] / rate["default"], "round_ratios": ratios,
            "ratio_same_inf": rate["vmd"] / rate["same_inf"],
            "ratio_uninformed": rate["vmd_u"] / rate["same"],
            "first": first, "first_seeds": first_seeds,
            "costs": {k: statistics.mean(x.cost for x in v) for k, v in runs.items()}}


def format_throughput(m: dict[str, Any]) -> str:
    q = m["query"]
    r = m["rate"]
    c = m["costs"]

    def verdict(x: float, target: float = TARGET) -> str:
        return "met" if x >= target else "NOT met"

    def spread(k: str) -> str:
        v = m["round_ratios"][k]
        return f"rounds {min(v):.2f}-{max(v):.2f}"

    n = m["rounds"]
    lines = [
        f"throughput on {m['scenario']} (robot -> G{q.group + 1}'s OOP), {n} x {m['time']:g} s "
        f"per planner in alternating order, seed {m['seed']}, same validity checker and "
        f"motion validator ({m.get('backend', 'python')} backend):",
        f"  VMDRRTstar              {r['vmd']:9.0f} iterations/s (VMD cost {c['vmd']:.1f})",
        f"  RRTstar, OMPL defaults  {r['default']:9.0f} iterations/s (VMD cost of its path "
        f"{c['default']:.1f})",
        f"  RRTstar, same settings  {r['same']:9.0f} iterations/s (VMD cost of its path "
        f"{c['same']:.1f}; range and r-disc rewiring as VMDRRTstar)",
        f"  VMDRRTstar-uninformed   {r['vmd_u']:9.0f} iterations/s (VMD cost {c['vmd_u']:.1f}; "
        "RRTstar inside, not InformedRRTstar)",
        f"  InformedRRTstar, same settings {r['same_inf']:9.0f} iterations/s (VMD cost of its "
        f"path {c['same_inf']:.1f})",
        f"  ratio VMDRRTstar / RRTstar, OMPL defaults: {m['ratio_default']:.2f} "
        f"({spread('default')}); target >= {TARGET:g} {verdict(m['ratio_default'])}",
        f"  ratio VMDRRTstar / RRTstar, same settings: {m['ratio_same']:.2f} "
        f"({spread('same')}); target >= {TARGET_SAME:g} "
        f"{verdict(m['ratio_same'], TARGET_SAME)}",
        f"  ratio VMDRRTstar-uninformed / RRTstar, same settings (same algorithm, only the "
        f"objective differs): {m['ratio_uninformed']:.2f} ({spread('uninformed')}); target >= "
        f"{TARGET_SAME:g} {verdict(m['ratio_uninformed'], TARGET_SAME)}",
        f"  ratio VMDRRTstar / InformedRRTstar, same settings: {m['ratio_same_inf']:.2f} "
        f"({spread('same_inf')})",
    ]
    for label, t in m["first"].items():
        lines.append(f"  median time to a first solution, robot -> {label}'s OOP "
                     f"({m['first_seeds']} seeds): {t * 1e3:.1f} ms (target <= 50 ms)")
    return "\n".join(lines)
