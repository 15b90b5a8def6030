"""Spacetime elements on their own: slice meshes and the art bound to them, ARAP animation of a
slice, extrusion into a tube of slices over time, and the vertex budget of a scene."""
