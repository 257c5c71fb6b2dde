"""Weld path planning for the Roboturb."""
