"""Names of every topic, service, frame and joint of the Roboturb node graph (ARCHITECTURE.md).

Topic names are relative, so ``-r __ns:=/cell_2`` moves a whole graph; in the default namespace
they resolve to the absolute names of the contract. No ROS imports.
"""

from typing import Final

# Frames (REP-103). All topics are expressed in FRAME_BASE.
FRAME_BASE: Final = 'roboturb_base'
FRAME_TOOL: Final = 'torch_tip'

# Joints as the thesis numbers them: joint_1 is the prismatic rail (m), the others revolute (rad).
JOINT_NAMES: Final = tuple(f'joint_{i}' for i in range(1, 8))

# Node names (executables carry the suffix _node).
NODE_SURFACE_MEASUREMENT: Final = 'surface_measurement'
NODE_PLANNER: Final = 'planner'
NODE_IK: Final = 'ik'
NODE_JOINT_DRIVER: Final = 'joint_driver'

# Topics (relative).
TOPIC_SURFACE_GRID: Final = 'roboturb/surface/grid'
TOPIC_SCENE_MARKERS: Final = 'roboturb/scene/markers'
TOPIC_SURFACE_MARKERS: Final = 'roboturb/surface/markers'     # the grid as a triangle mesh
TOPIC_PLAN: Final = 'roboturb/plan'
TOPIC_PLAN_MARKERS: Final = 'roboturb/plan/markers'
# the plan markers' namespace of the points §2.5 cut out of the paths' loops (POINTS)
NS_LOOPS_CUT: Final = 'loops_cut'
TOPIC_JOINT_TRAJECTORY: Final = 'roboturb/joint_trajectory'     # the IK's latched preview
TOPIC_DRIVER_COMMAND: Final = 'joint_driver/joint_trajectory'    # the driver's ~/joint_trajectory
TOPIC_TOOL_POSE: Final = 'roboturb/tool_pose'
TOPIC_WRENCH: Final = 'roboturb/wrench'
TOPIC_JOINT_STATES: Final = 'joint_states'
TOPIC_ROBOT_DESCRIPTION: Final = 'robot_description'
TOPIC_DIAGNOSTICS: Final = 'diagnostics'

# Services (std_srvs/Trigger), private to their node.
SERVICE_MEASURE: Final = '~/measure'
SERVICE_PLAN: Final = '~/plan'
SERVICE_SOLVE: Final = '~/solve'
SERVICE_EXECUTE: Final = '~/execute'
SERVICE_START: Final = '~/start'
SERVICE_STOP: Final = '~/stop'
# The driver's own command topic, as it names it.
DRIVER_COMMAND_PRIVATE: Final = '~/joint_trajectory'
