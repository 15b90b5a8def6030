"""Host arrays -> the Warp Model on the simulation device, and the State a pack starts from."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import warp as wp

from solver.types import Model, State

# Warp dtypes whose host arrays are int32; every other Model array is float32 on the host.
INTEGER_DTYPES = (wp.int32, wp.vec3i)


def upload(host: dict, device: str) -> Model:
    """The Model from `host`, which holds every Model field by name: numpy arrays for the fields that
    `solver.types.device_array` / `device_vector` mark, made Warp arrays / vectors of their dtype on
    `device`; plain values for the rest."""
    names = {f.name for f in fields(Model)} - {"device"}
    if host.keys() != names:
        raise ValueError(f"model fields missing: {sorted(names - host.keys())}, unknown: {sorted(host.keys() - names)}")
    values = {}
    for f in fields(Model):
        if f.name == "device":
            continue
        value = host[f.name]
        if "warp_array" in f.metadata:
            dtype = f.metadata["warp_array"]
            scalar = np.int32 if dtype in INTEGER_DTYPES else np.float32
            value = wp.array(np.ascontiguousarray(value, dtype=scalar), dtype=dtype, device=device)
        elif "warp_vector" in f.metadata:
            value = f.metadata["warp_vector"](*value)
        values[f.name] = value
    return Model(device=device, **values)


def initial_state(model: Model) -> State:
    """At the reference, at rest, at the initial scale."""
    return State(
        positions=wp.clone(model.reference),
        velocities=wp.zeros(model.vertex_count, dtype=wp.vec3, device=model.device),
        slice_scale=wp.ones(model.slice_count, dtype=wp.float32, device=model.device),
    )
