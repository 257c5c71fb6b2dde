# Inertial parameters of the Roboturb links: ESTIMATES (the seeds give none), from the link
# sizes of the kinematic model (roboturb.yaml) (a1 = 150 mm, a2 = 300 mm, torch 300 mm) and aluminium/steel
# masses typical of a 7-joint welding manipulator of this size. com: centre of mass in the link
# frame (the frame of the joint that moves the link; parallel to the base at q = 0), m;
# box: L x H x W of a uniform box at the com (inertia), m; or inertia_diag, kg m^2.
gravity: 9.81
links:
  carriage: {mass: 12.0, com: [0.0, 0.0, 0.04], box: [0.20, 0.25, 0.08]}
  shoulder: {mass: 5.0, com: [0.0, 0.0, 0.0], box: [0.12, 0.12, 0.12]}
  arm:      {mass: 3.5, com: [0.075, 0.0, 0.0], box: [0.19, 0.08, 0.08]}
  forearm:  {mass: 4.0, com: [0.15, 0.0, -0.045], box: [0.34, 0.07, 0.07]}
  wrist_1:  {mass: 1.2, com: [0.0, 0.0, 0.0], box: [0.08, 0.06, 0.06]}
  wrist_2:  {mass: 1.0, com: [0.0, 0.0, 0.0], box: [0.06, 0.06, 0.06]}
  wrist_3:  {mass: 1.8, com: [0.0, 0.0, -0.12], box: [0.05, 0.05, 0.30]}
