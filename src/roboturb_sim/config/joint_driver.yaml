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
    # 'position' (the trajectory, whatever the surface does), 'hybrid' (seed 002 eq. 24-29: position on the surface tangents and orientation, contact_force along the torch axis) or 'impedance' (eq. 18: the tip a mass-spring-damper about the trajectory's, impedance_* parameters)
    control_mode: position
    # simulate the true surface the tool tip can touch (compliant)
    surface: false
    # 'plane' (surface_point, surface_normal) or 'blade' (the surface_measurement node's default blade and crater, noiseless, moved surface_offset along its normal)
    surface_shape: plane
    # plane: a point of the true surface, m (roboturb_base) [-10 .. 10]
    surface_point: [0.0, 0.0, -1.0]
    # plane: its normal, out of the material [-1 .. 1]
    surface_normal: [0.0, 0.0, 1.0]
    # the true surface moved along its normal (out of the material: towards the tool), m [-0.05 .. 0.05]
    surface_offset: 0.0
    # normal stiffness of the surface, N/m [1 .. 1e+07]
    surface_stiffness: 30000.0
    # normal damping of the surface, N s/m [0 .. 100000]
    surface_damping: 100.0
    # Coulomb friction coefficient tool/surface [0 .. 2]
    surface_friction: 0.3
    # below this sliding speed friction is viscous (mu F_n / slip speed, N s/m), m/s; the 1 kHz RK4 needs it above about mu F_n dt / (2.8 m_tip) [1e-05 .. 1]
    surface_slip_speed: 0.005
    # hybrid mode: force setpoint along the torch axis (into the surface), N [0 .. 500]
    contact_force: 5.0
    # hybrid mode: integral gain of the force law, 1/s [0 .. 1000]
    force_gain: 20.0
    # hybrid mode: damping along the normal, N s/m [0 .. 100000]
    normal_damping: 200.0
    # impedance mode: M_d diagonal (x, y, z in kg; rotations in kg m^2) [0.0001 .. 1000]
    impedance_mass: [2.0, 2.0, 2.0, 0.02, 0.02, 0.02]
    # impedance mode: K_d diagonal (N/m; N m/rad) [0 .. 1e+07]
    impedance_stiffness: [4000.0, 4000.0, 4000.0, 20.0, 20.0, 20.0]
    # impedance mode: zeta of every axis, D_d = 2 zeta sqrt(M_d K_d) [0 .. 5]
    impedance_damping_ratio: 0.8
    # a normal force above this is a fault, N [0.1 .. 10000]
    max_force: 60.0
    # a penetration beyond this is a fault, m [1e-05 .. 0.1]
    max_depth: 0.005
    # out of contact this long after contact: a fault, s [0.001 .. 10]
    contact_lost_time: 0.05
    # wrist sensor bias (an untared sensor): the force it reads with no load, N, torch_tip frame [-100 .. 100]
    sensor_bias: [0.0, 0.0, 0.0]
    # wrist sensor noise on the normal force, N (one sigma) [0 .. 10]
    sensor_noise: 0.05
    # check every commanded motion against the scene's walls and stop the arm near one (false: no guard, for studies; said on /diagnostics)
    guard: true
    # protective stop where a monitored point comes closer than this to a wall while the arm moves, m (0: half the scene's distmin) [0 .. 1]
    guard_margin: 0.0
    # a commanded motion is refused where a monitored point comes closer than distmin less this to a wall, m (the IK holds a point at distmin at its samples; between them the interpolated motion of the default layer 1 cuts 0.47 mm into it) [0 .. 0.01]
    guard_tolerance: 0.001
    # joint_states rate, Hz (wall clock) [1 .. 1000]
    publish_rate: 100.0
    # simulated seconds per wall second, at most: a tick simulates what it can afford in 50% of its period (real_time_factor in /diagnostics) [0.01 .. 100]
    time_scale: 1.0
    # take ~/joint_trajectory off DDS in a child process, so that a large trajectory never stalls joint_states (read at start-up)
    command_process: true
    # joint positions at start-up (m, rad): the description's park posture, clear of the default scene and blade [-10 .. 10]
    initial_positions: [0.25, -0.05, -0.85, 1.235, 0.0, 0.6, -0.385]
    # scene the guard keeps the arm clear of ("" = the installed default scene, "none" = no obstacles)
    scene_file: ""
