"""The Roboturb cell as a whole: the main job and its report, the launcher, the studies."""

from roboturb_msgs_py.entry import quiet_entry

# the executables (setup.py): their modules load with Ctrl-C ending the process quietly
run_main_job = quiet_entry('roboturb_bringup.main_job')
run_record = quiet_entry('roboturb_bringup.graph_tap')
run_foxglove_bridge = quiet_entry('roboturb_bringup.foxglove_bridge')
run_studies = quiet_entry('roboturb_bringup.studies')
