# Built-in scenario "fig14": the dynamic experiment of the paper's Section IV.C / Fig. 14.
# Four groups stand in a 12 m x 12 m lab (stage I). At t = 18-28 s the lone person G4 (q7)
# walks to a new place (stage II). At t = 36-48 s q3 leaves the trio G1 and joins the pair
# G2 (stage III; q4 and q5 turn to let q3 in): G1' = {q1, q2} and G2' = {q3, q4, q5} are new
# groups to visit.
name: fig14
description: Fig. 14-like dynamic scene - a lone person relocates, then a member of one group joins another
angle_unit: deg
map:
  bounds: [0, 0, 12, 12]
obstacles:
  - circle: {x: 6.0, y: 1.0, radius: 0.4}
    margin: 0.2
robot:
  x: 1.0
  y: 1.0
  heading: 0
  radius: 0.25
people:
  # G1: a trio; q3 leaves it in stage III
  - {id: q1, x: 2.7, y: 8.5, heading: 30}
  - {id: q2, x: 3.7, y: 8.5, heading: 150}
  - id: q3
    x: 3.2
    y: 9.35
    heading: -90
    waypoints:
      - {t: 0, x: 3.2, y: 9.35, heading: -90}
      - {t: 36, x: 3.2, y: 9.35, heading: -90}
      - {t: 41, x: 5.6, y: 11.2}
      - {t: 45, x: 8.0, y: 11.2}
      - {t: 48, x: 8.8, y: 9.65, heading: -90}
  # G2: a pair face to face; q3 joins it and the two turn to open the circle for q3
  - id: q4
    x: 8.3
    y: 8.8
    heading: 0
    waypoints:
      - {t: 0, x: 8.3, y: 8.8, heading: 0}
      - {t: 47, x: 8.3, y: 8.8, heading: 30}
  - id: q5
    x: 9.3
    y: 8.8
    heading: 180
    waypoints:
      - {t: 0, x: 9.3, y: 8.8, heading: 180}
      - {t: 47, x: 9.3, y: 8.8, heading: 150}
  # G3: a pair at an angle
  - {id: q6, x: 8.4, y: 2.8, heading: 45}
  - {id: q8, x: 9.2, y: 3.6, heading: -135}
  # G4: one person, who walks to a new place in stage II
  - id: q7
    x: 5.5
    y: 5.0
    heading: 0
    waypoints:
      - {t: 0, x: 5.5, y: 5.0, heading: 0}
      - {t: 18, x: 5.5, y: 5.0, heading: 0}
      - {t: 28, x: 4.0, y: 2.6, heading: 45}
