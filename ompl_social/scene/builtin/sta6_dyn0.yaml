# Built-in scenario "sta6_dyn0" (paper Table II): 6 static people, none moving
# Same 14 m x 14 m map as "default".
name: sta6_dyn0
description: 6 static people, none moving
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
  # a pair talking face to face
  - {id: p1, x: 2.4, y: 3.6, heading: 0}
  - {id: p2, x: 3.6, y: 3.6, heading: 180}
  # a pair at an angle
  - {id: p3, x: 2.0, y: 12.3, heading: -45}
  - {id: p4, x: 2.9, y: 11.4, heading: 135}
  # two people on their own
  - {id: p5, x: 12.2, y: 5.0, heading: 180}
  - {id: p6, x: 9.6, y: 12.2, heading: -90}
