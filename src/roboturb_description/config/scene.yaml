# The default scene: the channel of the default turbine, what the arm must not touch
# (ARCHITECTURE.md, "The robot and the cell as data", scene v3; seed 001 §4.4, §7.3, §8.2).
# Placed once, as data, from the turbine's geometry around the default blade region
# (roboturb_sim.blade: centre (0.30, 0.25, -0.28) m in roboturb_base, the rail along y, the
# blade's normal +z):
# * next_blade: the suction side of the next blade across the channel, a triangle mesh: the
#   default blade's surface carried 0.44 m along its normal, curved along the rail as the blade
#   (r_long 1.5 m: z = 0.16 + (y - 0.25)^2 / 3), straight across it; the normals face the
#   repaired blade (-z). Written by scripts/next_blade.py (its docstring says why straight
#   across).
# * band: the runner's band closing the channel across the rail, a surface of revolution about
#   the runner's axis: here a cylinder of radius 1.2 m about an axis along x through the
#   channel's middle (z = -0.06), nearest the rail 0.02 m before the region's lower edge
#   (y = 0.10 - 0.02); the arm works inside it. Along the rail it closes in by 20 mm at the
#   blades' surfaces.
# scene_planes.yaml is the same channel with both walls as planes.
# The Roboturb's redundant rail moves the elbow along the rail and across it, not vertically,
# and cannot move the spherical wrist or the torch (their positions follow from the torch's
# position and axis; the axis' roll turns the torch only): the band is where collision control
# works; a point of the wrist or the torch closer than Distmin to a wall, or the upper arm
# pressed on both walls at once, has no posture, and the IK says which and why.
distmin: 0.03
cylinders:
  - {name: band, point: [0.0, 1.28, -0.06], axis: [1.0, 0.0, 0.0], radius: 1.2, free: inside}
meshes:
  - {name: next_blade, file: next_blade.stl}
# the link volumes kept Distmin away (roboturb_description volumes: capsules; with a mesh in
# the scene each capsule is watched at its point nearest each wall, sliding along it): the arm
# from the shoulder out. The carriage and the shoulder housing ride the rail through the band
# and 10 mm under the next blade; the redundancy cannot move them, so they are the cell's
# layout, not the IK's to avoid.
links: [arm, forearm, wrist_1, wrist_2, wrist_3, torch]
monitored:
  # the elbow: joint_4's centre, fixed on the upper arm (seed 001, §4.4, Fig. 4.17)
  - {name: elbow, link: arm, xyz: [0.150, 0.0, 0.0]}
  # the wrist centre (joints 5-7 intersect there) and a point halfway down the 0.3 m torch
  - {name: wrist_centre, link: wrist_1, xyz: [0.0, 0.0, 0.0]}
  - {name: torch_body, link: wrist_3, xyz: [0.0, 0.0, -0.15]}
