# surface_measurement node: the simulated laser scanner (default blade or a grid file).
# Generated from the settings dataclass (one declaration per parameter): python -m roboturb_bringup.config_files
surface_measurement:
  ros__parameters:
    # region length along the blade frame x (long direction), m [0.01 .. 5]
    length: 0.3
    # region width along y, m [0.01 .. 5]
    width: 0.15
    # grid spacing of the scan, m [0.0001 .. 0.1]
    spacing: 0.005
    # radius of curvature along x (> 0 bends towards +z), m [-100 .. 100]
    r_long: 1.5
    # radius of curvature along y, m [-100 .. 100]
    r_across: -0.6
    # maximum depth of the crater, m [0 .. 0.2]
    crater_depth: 0.016
    # number of small pits in the crater [0 .. 10000]
    pits: 40
    # largest pit depth, m [0 .. 0.01]
    pit_depth: 0.0008
    # pit radius (one sigma), m [0.0001 .. 0.05]
    pit_sigma: 0.0025
    # laser noise, one sigma along z, m [0 .. 0.01]
    noise: 5.0e-05
    # fraction of interior points lost (NaN) [0 .. 0.49]
    dropout: 0.0
    # random seed of the scan [0 .. 2.14748e+09]
    seed: 7
    # blade frame origin in roboturb_base, m [-10 .. 10]
    position: [0.3, 0.25, -0.28]
    # blade frame roll, pitch, yaw in roboturb_base (x along the rail), rad [-7 .. 7]
    rpy: [0.0, 0.0, 1.5707963267948966]
    # replay this grid file (.npy or .csv) instead of the default blade ("" = the default blade)
    grid_file: ""
    # frame of the published grid (the contract requires roboturb_base)
    frame_id: roboturb_base
    # scene shown on roboturb/scene/markers, the same the IK avoids and the driver guards ("" = the installed default scene, "none" = no obstacles)
    scene_file: ""
    # organize unorganized clouds (PointCloud2, height 1, in roboturb_base) from this topic into the grid ("" = none)
    raw_cloud_topic: ""
    # region of interest of a cloud, lower corner in roboturb_base, m (roi_min = roi_max: none) [-10 .. 10]
    roi_min: [0.0, 0.0, 0.0]
    # region of interest of a cloud, upper corner, m [-10 .. 10]
    roi_max: [0.0, 0.0, 0.0]
    # region of interest of a cloud: around its deepest deviation from a smooth fit
    auto_roi: false
    # cloud points farther than this many robust sigmas from the local fit are outliers [1 .. 100]
    outlier_sigma: 4.0
