"""Readers that turn source files into FaceSets, skeleton specs and motion."""
