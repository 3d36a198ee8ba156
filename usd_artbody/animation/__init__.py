"""Keyframe animation of the joints (the paper's animation module)."""
