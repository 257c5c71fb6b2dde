# The channel of the default turbine with its two walls as planes (the default scene before
# scene v3's curved walls, kept for comparison and for the tests of planes; the default is
# scene.yaml). What the arm must not touch (ARCHITECTURE.md, "The robot and the cell as data";
# seed 001 §4.4, §7.3, §8.2). Placed once, as data, from the turbine's geometry around the
# default blade region (roboturb_sim.blade:
# centre (0.30, 0.25, -0.28) m in roboturb_base, the rail along y, the blade's normal +z):
# * next_blade: the suction side of the next blade across the channel, 0.44 m from the repaired
#   blade's surface at the region's centre (z = -0.28 + 0.44), facing it (normal -z);
# * band: the runner's band closing the channel across the rail, 0.02 m before the region's
#   lower edge along the rail (y = 0.10 - 0.02), normal +y (the thesis's chapter-7 wall).
# The Roboturb's one redundant joint moves the elbow along the rail and across it, not
# vertically, and cannot move the spherical wrist or the torch at all (their positions follow
# from the torch pose): the band is where collision control works (it holds the elbow over about
# a quarter of layer 1); a point of the wrist or the torch closer than Distmin to a wall, or the
# elbow pressed on both walls at once, has no posture, and the IK says which and why.
# The flat next blade leaves the upper arm, held at the band, 0.03 mm of room at layer 1's
# points 355-364: run this scene with the IK's execution_margin:=0.0 (with the default 1 mm
# the tube must be held at both walls in turn there, abruptly: joint velocities jump by up to
# 1.1 rad/s).
distmin: 0.03
planes:
  - {name: next_blade, point: [0.0, 0.0, 0.16], normal: [0.0, 0.0, -1.0]}
  - {name: band, point: [0.0, 0.08, 0.0], normal: [0.0, 1.0, 0.0]}
# the link volumes kept Distmin away (roboturb_description volumes: capsules; each end watched,
# exact for planes): the arm from the shoulder out. The carriage and the shoulder housing ride
# the rail through the band's plane and 10 mm under the next blade; the redundancy cannot move
# them, so they are the cell's layout, not the IK's to avoid.
links: [arm, forearm, wrist_1, wrist_2, wrist_3, torch]
monitored:
  # the elbow: joint_4's centre, fixed on the upper arm (seed 001, §4.4, Fig. 4.17)
  - {name: elbow, link: arm, xyz: [0.150, 0.0, 0.0]}
  # the wrist centre (joints 5-7 intersect there) and a point halfway down the 0.3 m torch
  - {name: wrist_centre, link: wrist_1, xyz: [0.0, 0.0, 0.0]}
  - {name: torch_body, link: wrist_3, xyz: [0.0, 0.0, -0.15]}
