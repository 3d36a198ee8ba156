"""The articulated body itself: schema names, Body/Joint views, joint types, skeleton specs,
FaceSets."""
