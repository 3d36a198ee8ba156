"""Kinematics over numpy arrays: forward kinematics (matrix propagation) and, later, IK."""
