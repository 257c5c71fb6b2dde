"""Simulated hardware of the Roboturb."""

from roboturb_msgs_py.entry import quiet_entry

# the executables (setup.py): their modules load with Ctrl-C ending the process quietly
run_surface_measurement_node = quiet_entry('roboturb_sim.surface_measurement_node')
run_joint_driver_node = quiet_entry('roboturb_sim.joint_driver_node')
run_organize_scan = quiet_entry('roboturb_sim.organize')
