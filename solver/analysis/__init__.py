"""Checks of a finished packing that do not simulate: contacts between elements in every frame,
and MuJoCo as an independent collision reference."""
