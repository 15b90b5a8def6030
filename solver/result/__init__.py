"""What a pack produces: the Packing (plain numpy, what exporters read), read back from a
simulation State, and its frames at any time."""
