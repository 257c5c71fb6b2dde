"""Inverse kinematics of the Roboturb by the Davies method with virtual chains."""

from roboturb_msgs_py.entry import quiet_entry

# the executables (setup.py): their modules load with Ctrl-C ending the process quietly
run_ik_node = quiet_entry('roboturb_ik.ik_node')
