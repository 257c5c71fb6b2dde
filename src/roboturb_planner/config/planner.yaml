# planner node: weld planning (seed 001, chapter 2, Algorithm 1, §7.2).
# Generated from the settings dataclass (one declaration per parameter): python -m roboturb_bringup.config_files
planner:
  ros__parameters:
    # distance between beads of a layer, m [0.0001 .. 0.1]
    dc: 0.006
    # layer height (bead height), m [0.0001 .. 0.05]
    cd: 0.003
    # electrode tip to surface distance of eq. 2.5, m [1e-05 .. 0.1]
    w: 0.003
    # chord tolerance of eq. 2.1, m [1e-07 .. 0.01]
    delta: 0.0001
    # intersection tolerance: largest final box diagonal, m [1e-07 .. 0.01]
    eps: 0.0001
    # a finer eps subdivides to this box only and follows the loops found there to eps (loops under ~8 seed_eps are not found), m [1e-07 .. 0.01]
    seed_eps: 0.0001
    # weld speed, m/s [0.0001 .. 1]
    weld_speed: 0.025
    # return speed (pilot arc only), m/s [0.0001 .. 1]
    return_speed: 0.05
    # transit speed between beads, m/s [0.0001 .. 1]
    transit_speed: 0.05
    # speed along the contour (layer 0), m/s [0.0001 .. 1]
    contour_speed: 0.02
    # largest number of layers [1 .. 1000]
    max_layers: 20
    # erosion loops shorter than this are left out of the contour pass, each named in the plan's warnings, m [0 .. 1]
    min_contour_loop: 0.01
    # 'auto' (the region's long direction), 'u' or 'v'
    path_direction: auto
    # depth below the reference that counts as erosion, m [0 .. 0.05]
    erosion_threshold: 0.0005
    # time before the first sample of each layer, s [0 .. 60]
    lead_in: 2.0
    # time at each change of segment, s [0 .. 60]
    dwell: 0.5
    # longest step along a path (IK and driver sampling), m [0.0001 .. 0.1]
    max_step: 0.004
    # spacing of the dense path polylines, m [1e-05 .. 0.01]
    dense_step: 0.001
    # R* of eq. 2.5 from the normal curvature averaged over this arc length (0: each point's own, as the thesis), m [0 .. 0.1]
    curvature_window: 0.01
    # each new path smoothed over this arc length before the next offset (0: not at all, as the thesis: its loops are then cut by §2.5 alone), m [0 .. 0.1]
    smooth_window: 0.003
    # the side of the surface the torch and scanner are on (3-vector) [-1 .. 1]
    outward: [0.0, 0.0, 1.0]
    # largest fraction of missing points that is filled [0 .. 0.5]
    max_hole_fraction: 0.05
    # largest hole (points) that is filled [0 .. 10000]
    max_hole_points: 9
    # write the plan as CSV here ("" = no file)
    csv_path: ""
