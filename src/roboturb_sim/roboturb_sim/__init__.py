"""Simulated hardware of the Roboturb."""
