"""Throughput of VMD-RRT* against RRT* with OMPL's C++ path-length objective.

One run on one scene (``default``, robot to the farthest group's OOP), with the same
validity checker and motion validator, the same seed and the same time budget: the ratio
of iterations per second, VMDRRTstar / RRTstar, once with RRTstar given VMDRRTstar's
steering settings (range 1.5 m, r-disc rewiring) and once with OMPL's defaults. Also the
median time to a first solution from the robot to the first group's OOP, and to the
farthest group's OOP, over seeds. Speed is measured here, never asserted in unit tests.
"""

from __future__ import annotations

import statistics
from typing import Any

__all__ = ["measure_throughput", "format_throughput"]


def measure_throughput(time: float = 2.0, seed: int = 1, first_seeds: int = 21,
                       scenario: str = "default") -> dict[str, Any]:
    from ompl import geometric as og

    from .benchmark import bench_query
    from .planning import DEFAULT_RANGE, PLANNERS, PlanningScene, plan_path
    from .scenario import load_scenario

    query, scene = bench_query(scenario)

    def rrtstar_same(si, sc, opts):  # noqa: ANN001, ANN202
        p = og.RRTstar(si)
        p.setRange(DEFAULT_RANGE)
        p.setKNearest(False)
        return p

    PLANNERS["_RRTstar-same-settings"] = rrtstar_same
    try:
        vmd = plan_path(scene, query.start, query.goal, planner="VMDRRTstar", time=time,
                        seed=seed)
        same = plan_path(scene, query.start, query.goal, planner="_RRTstar-same-settings",
                         time=time, seed=seed)
        dflt = plan_path(scene, query.start, query.goal, planner="RRTstar", time=time,
                         seed=seed)
    finally:
        del PLANNERS["_RRTstar-same-settings"]
    from .analysis import analyse_scene

    sc = load_scenario(scenario)
    an = analyse_scene(sc)
    first: dict[str, float] = {}
    for label, group in (("G1", 0), (f"G{query.group + 1}", query.group)):
        sc_g = PlanningScene.from_analysis(an, target=group, cost_grid=scene.cost_grid)
        ts = []
        for s in range(first_seeds):
            r = plan_path(sc_g, sc.robot_pose[:2], None, planner="VMDRRTstar", time=1.0,
                          seed=s, improve_time=0.0)
            ts.append(r.first_solution_time)
        first[label] = statistics.median(ts)
    rate = {k: r.iterations / r.solve_time for k, r in
            (("vmd", vmd), ("same", same), ("default", dflt))}
    return {"scenario": scenario, "query": query, "time": time, "seed": seed,
            "rate": rate, "ratio_same": rate["vmd"] / rate["same"],
            "ratio_default": rate["vmd"] / rate["default"], "first": first,
            "first_seeds": first_seeds, "costs": {"vmd": vmd.cost, "same": same.cost,
                                                  "default": dflt.cost}}


def format_throughput(m: dict[str, Any]) -> str:
    q = m["query"]
    r = m["rate"]
    lines = [
        f"throughput on {m['scenario']} (robot -> G{q.group + 1}'s OOP), {m['time']:g} s, "
        f"seed {m['seed']}, same validity checker and motion validator:",
        f"  VMDRRTstar              {r['vmd']:9.0f} iterations/s "
        f"(VMD cost {m['costs']['vmd']:.1f})",
        f"  RRTstar, same settings  {r['same']:9.0f} iterations/s (VMD cost of its path "
        f"{m['costs']['same']:.1f})",
        f"  RRTstar, OMPL defaults  {r['default']:9.0f} iterations/s (VMD cost of its path "
        f"{m['costs']['default']:.1f})",
        f"  ratio VMDRRTstar / RRTstar: {m['ratio_same']:.2f} (same settings), "
        f"{m['ratio_default']:.2f} (OMPL defaults); target >= 0.5",
    ]
    for label, t in m["first"].items():
        lines.append(f"  median time to a first solution, robot -> {label}'s OOP "
                     f"({m['first_seeds']} seeds): {t * 1e3:.1f} ms (target <= 50 ms)")
    return "\n".join(lines)
