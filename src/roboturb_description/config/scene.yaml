# The default scene: what the arm must not touch (ARCHITECTURE.md, "The robot and the cell as data").
# One vertical wall across the rail, the thesis's chapter-7 set-up (seed 001, §7.3): a collision
# plane near the elbow. It is placed once, as data: where the elbow of the free-mode solution of
# layer 1 of the default blade would come closer than Distmin from bead 6 on (the former main
# job searched for this plane with local IK solves; its result is written here). The channel
# between two blades with more monitored points is the collision-avoidance issue's work.
distmin: 0.03
planes:
  - {name: wall_ch7, point: [0.0, -0.011275684875785744, 0.0], normal: [0.0, 1.0, 0.0]}
monitored:
  # the elbow: joint_4's centre, fixed on the upper arm (seed 001, §4.4, Fig. 4.17)
  - {name: elbow, link: arm, xyz: [0.150, 0.0, 0.0]}
