# The Roboturb kinematic model: the one source of truth for geometry (seed 001, §4.4, Fig. 4.16).
# Fig. 4.16 is not in the text; this project's choice, consistent with §4.4 and §7.4:
#   base frame roboturb_base: x towards the blade (forward), y along the rail, z up;
#   every link frame is parallel to the base frame at q = 0, placed on its joint;
#   joint_1  rail: prismatic along y (the carriage, body 1);
#   joint_2  shoulder on the carriage: revolute about y (the rail direction), so with the arm
#            stretched forward it moves the tool mainly vertically (§7.4);
#   joint_3  body 3 (length a1 = 150 mm along x): revolute about z;
#   joint_4  elbow at the end of body 3: revolute about z; body 4 (the forearm) reaches
#            a2 = 300 mm forward and drops d4 = 89 mm along the elbow axis to the wrist;
#   joint_5..7 spherical wrist at the end of body 4, axes x, y, z meeting at the wrist centre;
#   torch_tip: a straight torch of length a3 = 300 mm on the wrist's last axis, so the torch
#            axis passes through the wrist centre; its z axis the torch axis (pointing down,
#            into the surface at q = 0), its x axis the welding direction (along the rail).
# The elbow (the point watched for collision, §4.4, Fig. 4.17) is joint_4's centre on body 3.
# Limits are estimates for the prototype (the seed gives none); acceleration limits (m/s^2,
# rad/s^2) bound what the IK publishes (ARCHITECTURE.md, /roboturb/joint_trajectory).
name: roboturb
lam: 6
root: roboturb_base
lengths: {a1: 0.150, a2: 0.300, a3: 0.300, d4: 0.089, shoulder_height: 0.100}
joints:
  - {name: joint_1, type: P, parent: roboturb_base, child: carriage, xyz: [0, 0, 0], axis: [0, 1, 0],
     limits: {lower: -0.40, upper: 1.20, velocity: 0.25, acceleration: 2.0, effort: 400.0}}
  - {name: joint_2, type: R, parent: carriage, child: shoulder, xyz: [0, 0, 0.100], axis: [0, 1, 0],
     limits: {lower: -1.40, upper: 1.40, velocity: 4.0, acceleration: 20.0, effort: 120.0}}
  - {name: joint_3, type: R, parent: shoulder, child: arm, xyz: [0, 0, 0], axis: [0, 0, 1],
     limits: {lower: -2.60, upper: 2.60, velocity: 4.0, acceleration: 20.0, effort: 80.0}}
  - {name: joint_4, type: R, parent: arm, child: forearm, xyz: [0.150, 0, 0], axis: [0, 0, 1],
     limits: {lower: -2.60, upper: 2.60, velocity: 4.0, acceleration: 20.0, effort: 60.0}}
  - {name: joint_5, type: R, parent: forearm, child: wrist_1, xyz: [0.300, 0, -0.089], axis: [1, 0, 0],
     limits: {lower: -3.00, upper: 3.00, velocity: 4.0, acceleration: 40.0, effort: 20.0}}
  - {name: joint_6, type: R, parent: wrist_1, child: wrist_2, xyz: [0, 0, 0], axis: [0, 1, 0],
     limits: {lower: -1.90, upper: 1.90, velocity: 4.0, acceleration: 40.0, effort: 20.0}}
  - {name: joint_7, type: R, parent: wrist_2, child: wrist_3, xyz: [0, 0, 0], axis: [0, 0, 1],
     limits: {lower: -3.00, upper: 3.00, velocity: 4.0, acceleration: 40.0, effort: 15.0}}
tool: {name: torch_tip, parent: wrist_3, xyz: [0, 0, -0.300], rpy: [pi, 0, pi/2]}
elbow: {body: arm, xyz: [0.150, 0, 0]}   # the default monitored point (config/scene.yaml)
# A configuration away from singularities (elbow bent, wrist centred), torch pointing down:
# where the IK starts each layer from (its elbow lies 7 mm from the default scene's band).
initial: [0.2, 0.0, -0.85, 1.235, 0.0, 0.0, -0.385]
# Where the arm rests when the driver starts: the same posture 50 mm further along the rail, the
# arm raised 0.05 rad about it and the torch tilted up 0.6 rad at the wrist (its tip 64 mm above
# the initial posture's, which is 4.9 mm inside the default blade). Every link capsule the
# default scene names keeps at least 35 mm from its walls (the upper arm's tube from the next
# blade: the base fixes the elbow's height; raising the arm brings it nearer), every monitored
# point 40 mm; the main job's moves from here to the contour and layer 1 keep Distmin.
park: [0.25, -0.05, -0.85, 1.235, 0.0, 0.6, -0.385]
# The arm's volumes (ARCHITECTURE.md, "The robot and the cell as data"): a capsule per link and
# for the torch body, a segment a-b in the link's frame and a radius, m. ESTIMATES of the
# prototype's housings (the seeds give no dimensions beyond the lengths above): tubes of 40 mm
# along a1 and from the elbow to the wrist centre, a 70 mm wrist housing, a 60 mm torch mount
# and a 24 mm torch body that stops 30 mm short of the tip (the contact tube and the arc touch
# the work by design). The URDF's <collision> elements are generated from these. With 50 mm
# tubes the default channel leaves layer 1 no posture: the upper arm, held off the band, comes
# within Distmin of the next blade (the base fixes the elbow's height; one redundant joint).
volumes:
  - {name: carriage, link: carriage, a: [0, -0.10, 0.04], b: [0, 0.10, 0.04], radius: 0.05}
  - {name: shoulder, link: shoulder, a: [0, -0.04, 0], b: [0, 0.04, 0], radius: 0.05}
  - {name: arm, link: arm, a: [0, 0, 0], b: [0.150, 0, 0], radius: 0.02}
  - {name: forearm, link: forearm, a: [0, 0, 0], b: [0.300, 0, -0.089], radius: 0.02}
  - {name: wrist_1, link: wrist_1, a: [-0.03, 0, 0], b: [0, 0, 0], radius: 0.035}
  - {name: wrist_2, link: wrist_2, a: [0, 0, 0], b: [0, 0, 0], radius: 0.035}
  - {name: wrist_3, link: wrist_3, a: [0, 0, 0], b: [0, 0, -0.06], radius: 0.03}
  - {name: torch, link: wrist_3, a: [0, 0, -0.06], b: [0, 0, -0.27], radius: 0.012}
# Encoder counts per unit (count/m for joint_1, count/rad for the others) for the .dat scaling
# of §7 ("scaled to the range of each joint's encoder") and the driver's quantization.
encoder_counts_per_unit: [200000.0, 162974.66, 162974.66, 162974.66, 81487.33, 81487.33, 81487.33]
