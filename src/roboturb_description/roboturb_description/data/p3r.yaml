# Planar redundant P3R of seed 001, §4.3.5 (Fig. 4.10): prismatic A along (Pa, Qa), revolute
# B, C, D with links L2, L3, L4 to the end effector E. Lengths are this project's choice (the
# seed gives none).
name: p3r
lam: 3
root: base
joints:
  - {name: A, type: P, parent: base, child: link1, xyz: [0.0, 0.0, 0.0], axis: [0.8, 0.6, 0]}
  - {name: B, type: R, parent: link1, child: link2, xyz: [0.0, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: C, type: R, parent: link2, child: link3, xyz: [0.4, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: D, type: R, parent: link3, child: link4, xyz: [0.3, 0.0, 0.0], axis: [0, 0, 1]}
tool: {parent: link4, xyz: [0.2, 0.0, 0.0]}
elbow: {body: link2, xyz: [0.4, 0.0, 0.0]}
lengths: {L2: 0.4, L3: 0.3, L4: 0.2}
