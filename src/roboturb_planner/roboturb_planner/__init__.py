"""Weld path planning for the Roboturb."""

from roboturb_msgs_py.entry import quiet_entry

# the executables (setup.py): their modules load with Ctrl-C ending the process quietly
run_planner_node = quiet_entry('roboturb_planner.planner_node')
