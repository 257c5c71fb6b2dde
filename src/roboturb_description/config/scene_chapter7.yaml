# The thesis's chapter-7 set-up (seed 001, §7.3) as the main job's `--config chapter7` uses it:
# one collision plane watched at the elbow only, the thesis's abrupt switch. Placed once, as
# data: with the plan of that configuration (20 mm between paths, beads across the region, the
# default blade) the free-mode elbow of layer 1 keeps more than Distmin from it on beads 1-6 and
# comes closer on bead 7 (roboturb_ik.roboturb.plane_for_bead, normal -y: the plane lies ahead of
# the elbow along the rail, a virtual limit for the elbow as in the thesis; the torch works
# beyond it). Measured when placed: collision control from bead 7, the rail reverses at the
# activation (+0.8 -> -8.5 mm/s), joint 2 unchanged (3e-11 rad).
distmin: 0.03
planes:
  - {name: wall_ch7, point: [0.0, 0.18178, 0.0], normal: [0.0, -1.0, 0.0]}
monitored:
  - {name: elbow, link: arm, xyz: [0.150, 0.0, 0.0]}
