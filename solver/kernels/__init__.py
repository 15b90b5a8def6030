"""The Warp kernels of one simulation step and the host functions that launch them: the spatial
grid and neighbour lists, collision, the boundary, the forces of paper Sect. 5, the constraints,
the per-run workspace, and the launcher that may split a launch over CPU threads."""
