# planner node: weld parameters (seed 001, §2.4.2 and §7.2).
planner:
  ros__parameters:
    dc: 0.006
    cd: 0.003
    w: 0.003
    delta: 1.0e-4
    eps: 1.0e-4
    weld_speed: 0.025
    return_speed: 0.05
    transit_speed: 0.05
    contour_speed: 0.02
    max_layers: 20
    path_direction: auto
    erosion_threshold: 5.0e-4
    lead_in: 2.0
    dwell: 0.5
    csv_path: ""
