"""One explicit step of the spacetime system (paper Sect. 5): forces, integration, the slice
constraints, a method's own projection, growth. The run loop (solver.run.loop) drives it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import warp as wp

from solver.kernels.boundary import contain
from solver.kernels.constraints import apply_slice_constraints, grow, integrate, progress_figures
from solver.kernels.forces import eval_forces
from solver.kernels.launch import Launcher
from solver.kernels.workspace import Workspace
from solver.types import Model, State

# Read back by `read_figures`: min g, mean g, widest open gap, open slices, diverged flag.
PROGRESS_FIGURES = 5


class Solver:
    """Advances a State by one step; `projection` (a method's, e.g. the rigid baseline's) runs
    after the slice constraints. `launcher` (solver.kernels.launch) splits the step's kernels over CPU
    threads; without one every launch is a single `wp.launch`. Its owner closes it."""

    def __init__(
        self, model: Model, projection: Callable[[Model, State], None] | None = None, launcher: Launcher | None = None
    ):
        self.model = model
        self.projection = projection
        self.work = Workspace(model, launcher)
        self.figures = wp.zeros(PROGRESS_FIGURES, dtype=wp.float32, device=model.device)

    def step(self, state: State, dt: float) -> None:
        eval_forces(self.model, state, self.work)
        integrate(self.model, state, self.work, dt)
        apply_slice_constraints(self.model, state, self.work)
        contain(self.model, state, self.work, dt)
        if self.projection is not None:
            self.projection(self.model, state)
        grow(self.model, state, self.work, state.slice_gap, dt)

    def read_figures(self, state: State) -> np.ndarray:
        """min g, mean g, widest open gap, open slices, diverged flag: the only device-to-host copy of the loop."""
        progress_figures(self.model, state, state.slice_gap, self.figures)
        return self.figures.numpy()
