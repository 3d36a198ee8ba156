"""File formats: readers that turn source files into FaceSets, skeleton specs and motion,
and the writers."""
