# Built-in scenario "default": a 14 m x 14 m room like the paper's Fig. 7, with eight
# static people in four groups and two walking pedestrians (six groups at t = 0).
name: default
description: Fig. 7-like scene - 8 static individuals, 2 moving pedestrians, 6 groups
angle_unit: deg
map:
  bounds: [0, 0, 14, 14]
obstacles:
  - rectangle: {x: 6.0, y: 0.0, width: 0.6, height: 3.6}
    margin: 0.2
  - rectangle: {x: 0.0, y: 8.6, width: 3.2, height: 0.6}
    margin: 0.2
  - circle: {x: 10.6, y: 7.4, radius: 0.6}
    margin: 0.2
  - rectangle: {x: 5.6, y: 10.8, width: 1.8, height: 1.0}
    margin: 0.2
  - polygon: [[11.0, 1.2], [13.0, 1.2], [12.0, 2.8]]
    margin: 0.2
robot:
  x: 1.0
  y: 1.0
  heading: 0
  radius: 0.25
people:
  # G1: a pair talking face to face
  - {id: p1, x: 2.4, y: 3.6, heading: 0}
  - {id: p2, x: 3.6, y: 3.6, heading: 180}
  # G2: three people in a circle
  - {id: p3, x: 9.0, y: 11.0, heading: 40}
  - {id: p4, x: 10.2, y: 11.0, heading: 140}
  - {id: p5, x: 9.6, y: 12.1, heading: -90}
  # G3: a pair at an angle
  - {id: p6, x: 2.0, y: 12.3, heading: -45}
  - {id: p7, x: 2.9, y: 11.4, heading: 135}
  # G4: one person looking at the room
  - {id: p8, x: 12.2, y: 5.0, heading: 180}
  # G5, G6: two pedestrians walking (timed waypoints, then standing)
  - id: m1
    x: 4.0
    y: 7.2
    heading: 0
    waypoints:
      - {t: 0, x: 4.0, y: 7.2}
      - {t: 16, x: 8.0, y: 6.0}
  - id: m2
    x: 12.8
    y: 9.4
    heading: 90
    waypoints:
      - {t: 0, x: 12.8, y: 9.4}
      - {t: 14, x: 12.6, y: 12.8, heading: 180}
