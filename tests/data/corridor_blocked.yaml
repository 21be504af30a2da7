# A variant of the built-in "corridor": the pair talks *across* the
# corridor, 0.96 m apart and face to face, as two colleagues do who meet in a passage. Their
# gaze space (R = 1.8 m) and personal discs fill the corridor's width, so the only way to
# the pair in the far room passes between them. At t = 20 s they walk on together through
# the corridor and stop in the far room's south-east corner (t = 32 s). A cruise observes
# them from the west, waits while they stand there, and goes on when they have left.
name: corridor_blocked
description: a pair talking across the 1.6 m corridor until t = 20 s, then walking away
angle_unit: deg
map:
  bounds: [0, 0, 16, 6]
obstacles:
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
  # G1: a pair face to face across the corridor, backs 0.3 m from the walls
  - id: a
    x: 8.0
    y: 2.52
    heading: 90
    waypoints:
      - {t: 20, x: 8.0, y: 2.52}
      - {t: 27, x: 12.3, y: 2.6}
      - {t: 32, x: 15.2, y: 0.7, heading: 90}
  - id: b
    x: 8.0
    y: 3.48
    heading: -90
    waypoints:
      - {t: 20, x: 8.0, y: 3.48}
      - {t: 27, x: 12.3, y: 3.3}
      - {t: 32, x: 15.2, y: 1.7, heading: -90}
  # G2: the pair talking in the far room, as in "corridor"
  - {id: c, x: 14.2, y: 4.2, heading: -120}
  - {id: d, x: 14.6, y: 3.2, heading: 140}
