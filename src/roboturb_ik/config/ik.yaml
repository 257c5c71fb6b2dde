# ik node: Davies method with virtual chains (seed 001, chapters 4-7).
ik:
  ros__parameters:
    layers: [0, 1]
    publish_layer: 1
    output_dir: out/ik
    encoder_scaling: true
    collision_enabled: false
    collision_plane_point: [0.2, 0.0, 0.0]
    collision_plane_normal: [-1.0, 0.0, 0.0]
    distmin: 0.03
    ke_dt: 1.0
    closure_tolerance: 1.0e-10
    max_iterations: 10
    long_direction: [0.0, 1.0, 0.0]
