# joint_driver node: the simulated PXI controller.
joint_driver:
  ros__parameters:
    control_rate: 1000.0
    publish_rate: 100.0
    time_scale: 1.0
    controller: linearizing
    kp: 400.0
    kd: 40.0
    path_tolerance: 0.05
    encoders: true
