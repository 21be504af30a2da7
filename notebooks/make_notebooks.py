"""Write the figure / table notebooks (without outputs). Run: python notebooks/make_notebooks.py"""

from __future__ import annotations

from pathlib import Path

import nbformat as nbf

HERE = Path(__file__).parent

SETUP = """\
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ompl_social import CruiseOptions, analyse_scene, cruise, load_scenario
from ompl_social.viz import cruise as plotting_cruise, scene as plotting

# an iteration budget makes a cruise independent of the load (the same on this machine for
# one seed); 1500 iterations find every plan of the built-in cruises for any seed
OPTS = CruiseOptions(seed=0, plan_iterations=1500, plan_time=5.0)"""

NOTEBOOKS = {
    "fig07_scene.ipynb": [
        ("md", "# Fig. 7: the simulated social scene\n\nThe built-in scenario `default` "
               "(14 m x 14 m, 8 static people and 2 walking pedestrians, six groups): "
               "(a) direction of the scene field V_gC with the OOPs and gaze spaces, "
               "(b) its magnitude."),
        ("code", SETUP),
        ("code", """\
sc = load_scenario("default")
scene = analyse_scene(sc, t=0.0)
print(scene.n_groups, "groups;", [len(c) for c in scene.oops], "OOP candidates each")
assert scene.n_groups == 6
fig = plotting.scene_figure(sc, scene.poses, scene.labels, scene.field, scene.oops,
                            title="default at t = 0 s")"""),
    ],
    "fig08_cruise.ipynb": [
        ("md", "# Fig. 8: auto-cruise among the groups\n\nThe robot orders the unvisited groups "
               "(open TSP tour), plans VMD-RRT* to the next OOP, drives to the sub-goal where "
               "the path leaves the circle r_rob = 1.9 m (green circles), re-perceives and "
               "re-decides. Yellow stars: OOPs reached; dotted: walking people."),
        ("code", SETUP),
        ("code", """\
sc = load_scenario("default")
res = cruise(sc, options=OPTS)
print(res.summary())
assert res.success
fig, ax = plt.subplots(figsize=(7, 7.5), constrained_layout=True)
plotting_cruise.draw_cruise(ax, sc, res)"""),
    ],
    "fig09_distance_tddm.ipynb": [
        ("md", "# Fig. 9: distance to the nearest person and dynamic determination\n\n"
               "(a) distance from the robot to the nearest person against D_thres = 0.4 m; "
               "(b) T_ddm = 1 at the sub-goals where the target group changed."),
        ("code", SETUP),
        ("code", """\
sc = load_scenario("default")
res = cruise(sc, options=OPTS)
fig, (a, b) = plt.subplots(2, 1, figsize=(8, 4.5), constrained_layout=True)
plotting_cruise.draw_nearest(a, res)
plotting_cruise.draw_tddm(b, res)
t, v = res.tddm
print(f"min distance {res.min_distance:.2f} m, {v.sum()} target changes over {len(v)} decisions")
assert res.min_distance >= sc.params.d_thres"""),
    ],
    "fig14_dynamic.ipynb": [
        ("md", "# Fig. 14: cruise in a dynamic social scene\n\nStage I: four groups. Stage II "
               "(t = 18-28 s): the lone person G4 walks to a new place. Stage III "
               "(t = 36-48 s): a member of G1 joins G2. The re-formed groups G1' and G2' are "
               "new (identity = member set) and are visited again."),
        ("code", SETUP),
        ("code", """\
sc = load_scenario("fig14")
fig, axes = plt.subplots(1, 3, figsize=(15, 5), constrained_layout=True)
for ax, t in zip(axes, (0.0, 30.0, 60.0)):
    s = analyse_scene(sc, t=t)
    plotting.draw_scene(ax, sc, s.poses, s.labels)
    plotting.draw_oops(ax, s.oops, all_candidates=False)
    ax.set_title(f"t = {t:g} s: {s.n_groups} groups")"""),
        ("code", """\
res = cruise(sc, options=OPTS)
print(res.summary())
print("visits:", [("+".join(a.group), round(a.time, 1)) for a in res.arrivals if a.visited])
assert {("q1", "q2"), ("q3", "q4", "q5")} <= set(res.visited)
fig = plotting_cruise.cruise_figure(sc, res)"""),
    ],
    "table2_r_rob.ipynb": [
        ("md", "# Table II: motion-space radius x social scenario\n\nA small run (1 trial "
               "per scenario at r_rob = 1.9 m); `ompl-social table2 --trials 10 --out DIR` "
               "runs the "
               "full table (see docs/cruise.md for measured numbers)."),
        ("code", SETUP),
        ("code", """\
from ompl_social.experiments.tables import TABLE2_SCENARIOS, table2, table2_markdown

trials = table2(TABLE2_SCENARIOS, r_robs=(1.9,), trials=1,
                options=CruiseOptions(plan_iterations=300, plan_time=5.0), workers=2)
print(table2_markdown(trials))
assert len(trials) == 4"""),
    ],
    "table3_planners.ipynb": [
        ("md", "# Table III: RRT, RRT* and VMD-RRT* inside the cruise\n\nA small run (1 trial "
               "per planner on `fig14`); `ompl-social table3 --trials 10 --out DIR` runs the "
               "full table."),
        ("code", SETUP),
        ("code", """\
from ompl_social.experiments.tables import TABLE3_PLANNERS, table3, table3_markdown

trials = table3("fig14", TABLE3_PLANNERS, trials=1,
                options=CruiseOptions(plan_iterations=300, plan_time=5.0), workers=2)
print(table3_markdown(trials))
assert {t.planner for t in trials} == set(TABLE3_PLANNERS)"""),
    ],
}


def main() -> None:
    for name, cells in NOTEBOOKS.items():
        nb = nbf.v4.new_notebook()
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                     "language": "python"}
        nb.cells = [nbf.v4.new_markdown_cell(src) if kind == "md" else nbf.v4.new_code_cell(src)
                    for kind, src in cells]
        nbf.write(nb, HERE / name)
        print("wrote", HERE / name)


if __name__ == "__main__":
    main()
