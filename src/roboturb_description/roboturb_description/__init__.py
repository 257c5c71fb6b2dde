"""The Roboturb and its cell as data: kinematic model, limits, encoders, inertias, the scene, and
the URDF generated from that data (ARCHITECTURE.md). No ROS imports; the shared rotation
primitives live in :mod:`.transforms` (compiled twins in :mod:`.kernels`).
"""
