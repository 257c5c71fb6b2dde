# surface_measurement node: the embedded default blade (roboturb_sim/blade.py, BladeSpec).
surface_measurement:
  ros__parameters:
    spacing: 0.005
    noise: 5.0e-5
    dropout: 0.0
    seed: 7
    grid_file: ""
