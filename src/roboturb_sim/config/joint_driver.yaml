# joint_driver node: the simulated PXI controller (seed 000).
# Generated from the settings dataclass (one declaration per parameter): python -m roboturb_bringup.config_files
joint_driver:
  ros__parameters:
    # control and integration rate, Hz (simulated time) [10 .. 20000]
    control_rate: 1000.0
    # 'linearizing' = 'eq_3_17' (seed 000, PD inside D), 'eq_3_20' (computed torque, PD outside D: kp, kd in N m/rad) or 'pd' (PD with gravity compensation)
    controller: linearizing
    # position gain of the error dynamics e" + kd e' + kp e = 0, 1/s^2 [0 .. 1e+06]
    kp: 400.0
    # velocity gain of the error dynamics, 1/s [0 .. 10000]
    kd: 40.0
    # tracking error that aborts, m or rad per joint [1e-06 .. 10]
    path_tolerance: 0.05
    # quantize measured positions to the encoder counts
    encoders: true
    # relative error of the controller model's masses (the controller's masses = plant's x (1 + this)) [-0.9 .. 10]
    controller_mass_error: 0.0
    # joint_states rate, Hz (wall clock) [1 .. 1000]
    publish_rate: 100.0
    # simulated seconds per wall second [0.01 .. 100]
    time_scale: 1.0
    # joint positions at start-up (m, rad) [-10 .. 10]
    initial_positions: [0.2, 0.0, -0.85, 1.235, 0.0, 0.0, -0.385]
