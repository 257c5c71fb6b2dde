# Planar four-bar of seed 001, §6.3.1 (Fig. 6.3): links a1 (ground, D->A) = 0.5 m,
# a2 (crank, A->B) = 1.0 m, a3 (coupler, B->C) = 0.5 m, a4 (rocker, C->D) = 1.0 m.
# Joint values are relative angles (child link direction minus parent link direction), so the
# seed's initial values q_A = pi/4, q_s = (-pi/4, -3pi/4, -pi/4) close the loop.
name: fourbar
lam: 3
root: link1
joints:
  - {name: A, type: R, parent: link1, child: link2, xyz: [0.0, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: B, type: R, parent: link2, child: link3, xyz: [1.0, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: C, type: R, parent: link3, child: link4, xyz: [0.5, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: D, type: R, parent: link4, child: link1, xyz: [1.0, 0.0, 0.0], axis: [0, 0, 1]}
q0: {A: pi/4, B: -pi/4, C: -3*pi/4, D: -pi/4}
lengths: {a1: 0.5, a2: 1.0, a3: 0.5, a4: 1.0}
study: {dt: 0.01, duration: 4.0}
