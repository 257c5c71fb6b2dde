# ik node: Davies method with virtual chains (seed 001, chapters 4-7).
# Generated from the settings dataclass (one declaration per parameter): python -m roboturb_bringup.config_files
ik:
  ros__parameters:
    # closure gain K_e times dt (1 = K_e = I/dt, eq. 6.16) [0.001 .. 1.999]
    ke_dt: 1.0
    # closure tolerance eps_f (Algorithm 2), m and rad [1e-15 .. 0.001]
    closure_tolerance: 1.0e-10
    # iteration cap of Algorithm 2 per point [1 .. 1000]
    max_iterations: 10
    # largest accepted condition number of N_s [10 .. 1e+15]
    cond_max: 10000000.0
    # the region's long direction: the rail follows the tool along it (eq. 7.1) [-1 .. 1]
    long_direction: [0.0, 1.0, 0.0]
    # smooth activation: the collision chain holds a point on a smooth schedule planned from a free-mode look-ahead (false: the thesis's abrupt switch)
    smooth_activation: true
    # smooth activation: the curvature of the schedule (about half the largest acceleration it adds to a point's distance from a wall), m/s^2 [0.001 .. 100]
    activation_accel: 0.05
    # the torch is symmetric about its axis: the task is the tip and the axis (5-D), the roll passive and joint 7 held still (false: the 6-D pose, the tool's x on the welding direction, as the thesis)
    torch_axis_free: true
    # kept beyond the scene's Distmin, room for the driver's tracking so that the executed motion keeps Distmin, m [0 .. 0.01]
    execution_margin: 0.001
    # plan layers to solve (0 = contour) [0 .. 1000]
    layers: [0, 1]
    # layer published on roboturb/joint_trajectory (one of layers) [0 .. 1000]
    publish_layer: 1
    # folder for the .dat and CSV files ("" = none)
    output_dir: out/ik
    # also write .dat files scaled to encoder counts
    encoder_scaling: true
    # scene file with the obstacle planes, monitored points and Distmin ("" = the installed default scene, the channel; "none" = no obstacles, free mode only)
    scene_file: ""
    # joint values each layer starts from (m, rad) [-10 .. 10]
    initial_configuration: [0.2, 0.0, -0.85, 1.235, 0.0, 0.0, -0.385]
    # the torch tip targets moved this far along the torch axis into the surface (a tool pressed on it in position control), m [-0.01 .. 0.01]
    press_depth: 0.0
    # send each new solution to the driver (default: only on ~/execute)
    auto_execute: false
    # rate of roboturb/tool_pose, from the latest joint_states, Hz [0.1 .. 100]
    tool_pose_rate: 10.0
