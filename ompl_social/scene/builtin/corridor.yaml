# Built-in scenario "corridor" (the paper's "further work": narrow places).
# Two rooms joined by a corridor 8 m long and 1.6 m wide (walls with 0.1 m reactive
# margins). A pair talks in the corridor, standing by its north wall face to face and turned
# a little towards the free side, as people do who stop to chat in a passage. Their
# observation positions would lie inside the walls (a pair's roots of eq 13 are 1.8 m to
# either side of it), so they have none: the robot passes them, its centre in a band about
# 0.25 m wide between their personal discs and the south wall, to the pair talking in the
# far room (the goal beyond them).
name: corridor
description: a pair talking in a 1.6 m corridor; the robot passes them to a pair in the far room
angle_unit: deg
map:
  bounds: [0, 0, 16, 6]
obstacles:
  # the corridor's walls: x 4-12 m, free between y = 2.2 and y = 3.8
  - rectangle: {x: 4.0, y: 0.0, width: 8.0, height: 2.2}
    margin: 0.1
  - rectangle: {x: 4.0, y: 3.8, width: 8.0, height: 2.2}
    margin: 0.1
robot:
  x: 1.5
  y: 3.0
  heading: 0
  radius: 0.25
people:
  # G1: a pair talking in the corridor, shoulders 0.3 m from the north wall
  - {id: a, x: 7.5, y: 3.5, heading: -5}
  - {id: b, x: 8.45, y: 3.5, heading: 185}
  # G2: a pair talking in the far room (the goal beyond the corridor)
  - {id: c, x: 14.2, y: 4.2, heading: -120}
  - {id: d, x: 14.6, y: 3.2, heading: 140}
