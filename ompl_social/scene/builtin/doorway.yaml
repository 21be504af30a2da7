# Built-in scenario "doorway" (the paper's "further work": narrow places).
# Two rooms separated by a 0.2 m wall with a 1 m door (y 4.5-5.5 m; 0.1 m reactive margins,
# so the robot's centre passes in a band 0.3 m wide). Just inside the east room a trio
# stands in a closed circle beside the door, one member with the door at their back; a
# pair talks further into the room. The robot starts in the west room and must pass the
# door, brushing the trio's gaze space (R = 2.0 m), to observe the trio (its nearest OOP is
# at the door) and the pair.
name: doorway
description: a trio standing beside a 1 m door the robot must pass, a pair beyond
angle_unit: deg
map:
  bounds: [0, 0, 14, 10]
obstacles:
  # the wall at x = 6.9-7.1 m with the door between y = 4.5 and y = 5.5
  - rectangle: {x: 6.9, y: 0.0, width: 0.2, height: 4.5}
    margin: 0.1
  - rectangle: {x: 6.9, y: 5.5, width: 0.2, height: 4.5}
    margin: 0.1
robot:
  x: 1.5
  y: 2.0
  heading: 0
  radius: 0.25
people:
  # G1: three people in a circle (radius 0.6 m) beside the door
  - {id: t1, x: 9.2, y: 7.42, heading: -120}
  - {id: t2, x: 8.3, y: 6.9, heading: 0}
  - {id: t3, x: 9.2, y: 6.38, heading: 120}
  # G2: a pair at an angle further into the room
  - {id: s1, x: 11.6, y: 2.4, heading: 45}
  - {id: s2, x: 12.4, y: 3.2, heading: -135}
