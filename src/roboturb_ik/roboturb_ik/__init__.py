"""Inverse kinematics of the Roboturb by the Davies method with virtual chains."""
