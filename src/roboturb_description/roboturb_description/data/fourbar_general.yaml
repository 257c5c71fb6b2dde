# A general (non-parallelogram) four-bar for the closure-error study. The seed's four-bar
# (fourbar.yaml: a1 = a3 = 0.5, a2 = a4 = 1.0) is a parallelogram: its relative joint angles
# are linear in the crank angle, so plain Euler (eq. 6.5) is exact there and shows no drift.
# Here the coupler is 0.8 m; q0 closes the loop at q_A = pi/4 (circle intersection, same branch
# as the seed's initial values).
name: fourbar_general
lam: 3
root: link1
joints:
  - {name: A, type: R, parent: link1, child: link2, xyz: [0.0, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: B, type: R, parent: link2, child: link3, xyz: [1.0, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: C, type: R, parent: link3, child: link4, xyz: [0.8, 0.0, 0.0], axis: [0, 0, 1]}
  - {name: D, type: R, parent: link4, child: link1, xyz: [1.0, 0.0, 0.0], axis: [0, 0, 1]}
q0: {A: pi/4, B: -1.226090237231078, C: -2.3263499315890765, D: -0.3745506481670864}
lengths: {a1: 0.5, a2: 1.0, a3: 0.8, a4: 1.0}
study: {dt: 0.01, duration: 4.0}
