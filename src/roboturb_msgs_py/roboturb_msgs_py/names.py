"""Names of every topic, service, frame and joint of the Roboturb node graph (ARCHITECTURE.md)."""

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

# Topics.
TOPIC_SURFACE_GRID: Final = '/roboturb/surface/grid'
TOPIC_PLAN: Final = '/roboturb/plan'
TOPIC_PLAN_MARKERS: Final = '/roboturb/plan/markers'
TOPIC_JOINT_TRAJECTORY: Final = '/roboturb/joint_trajectory'
TOPIC_TOOL_POSE: Final = '/roboturb/tool_pose'
TOPIC_JOINT_STATES: Final = '/joint_states'
TOPIC_DIAGNOSTICS: Final = '/diagnostics'

# Services (std_srvs/Trigger), private to their node.
SERVICE_MEASURE: Final = '~/measure'
SERVICE_PLAN: Final = '~/plan'
SERVICE_SOLVE: Final = '~/solve'
SERVICE_START: Final = '~/start'
SERVICE_STOP: Final = '~/stop'

# Plan point kinds (field `kind` of /roboturb/plan).
KIND_WELD: Final = 0
KIND_RETURN: Final = 1
KIND_TRANSIT: Final = 2
KIND_CONTOUR: Final = 3
KIND_NAMES: Final = {KIND_WELD: 'weld', KIND_RETURN: 'return', KIND_TRANSIT: 'transit',
                     KIND_CONTOUR: 'contour'}

# Layer 0 of a plan is the contour of the eroded region.
LAYER_CONTOUR: Final = 0
