"""The whole-slice push out of another element (solver.kernels.forces.escape_kernel), against the same
figure computed here from the positions and the collision pass's inside flags."""

import numpy as np
import warp as wp
from scenes import small_scene

from solver.kernels.boundary import eval_boundary_forces
from solver.kernels.forces import (
    ESCAPE_SHARE,
    escape_kernel,
    eval_collision_forces,
    eval_escape_forces,
    eval_slice_centroids,
)
from solver.kernels.workspace import Workspace
from solver.model_build import build_model

wp.init()


def slices_of(model, element: int) -> np.ndarray:
    return np.flatnonzero(model.slice_element.numpy() == element)


def nest(model, state, inner: int, outer: int, shrink: float, shift: tuple[float, float]) -> None:
    """Every slice of `inner` moved onto `outer`'s slice of the same index: at `shrink` of its size,
    its centroid `shift` (box units) off the other's."""
    positions = state.positions.numpy()
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    for a, b in zip(slices_of(model, outer), slices_of(model, inner)):
        under, over = positions[first[a] : first[a] + count[a], :2], positions[first[b] : first[b] + count[b], :2]
        positions[first[b] : first[b] + count[b], :2] = (
            under.mean(axis=0) + np.asarray(shift) + shrink * (over - over.mean(axis=0))
        )
    state.positions.assign(positions)


def escape_forces(model, state, min_share: float = ESCAPE_SHARE) -> tuple[np.ndarray, np.ndarray]:
    """The escape push alone on every vertex (at the solver's threshold, or `min_share`), and the
    collision pass's inside flags it read."""
    work = Workspace(model)
    eval_boundary_forces(model, state, work)
    eval_collision_forces(model, state, work)
    eval_slice_centroids(model, state, work)
    work.forces.zero_()
    if min_share == ESCAPE_SHARE:
        eval_escape_forces(model, state, work)
    else:
        wp.launch(
            escape_kernel,
            dim=model.slice_count,
            device=model.device,
            inputs=[
                0,
                model.slice_first_vertex,
                model.slice_vertex_count,
                model.slice_boundary_count,
                model.slice_element,
                model.element_first_slice,
                model.element_slice_count,
                model.guided_elements,
                model.options.k_penetration,
                min_share,
                state.positions,
                work.vertex_inside_element,
                work.slice_centroid,
            ],
            outputs=[work.forces],
        )
    return work.forces.numpy(), work.vertex_inside_element.numpy()


def expected_push(model, positions, inside, s: int, away_from_slice: int, share_of_slice: int, element: int):
    """k_penetration x mean outline radius of slice s x the share of slice `share_of_slice`'s outline
    inside `element`, along the unit vector from slice `away_from_slice`'s centroid to s's."""
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    outline = model.slice_boundary_count.numpy()

    def centroid(k):
        return positions[first[k] : first[k] + count[k], :2].mean(axis=0)

    ring = positions[first[s] : first[s] + outline[s], :2]
    radius = np.linalg.norm(ring - centroid(s), axis=1).mean()
    flags = inside[first[share_of_slice] : first[share_of_slice] + outline[share_of_slice]]
    share = np.mean(flags == element)
    away = centroid(s) - centroid(away_from_slice)
    return model.options.k_penetration * radius * share * away / np.linalg.norm(away), share


def slice_forces(model, forces, s: int) -> np.ndarray:
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    return forces[first[s] : first[s] + count[s]]


def test_an_unguided_slice_inside_another_gets_no_push():
    # Wholly inside (every outline vertex flagged), but neither element is guided: the per-vertex
    # pushes of the collision pass are all it gets.
    model, state, _ = build_model(small_scene(count=2, slices=4, guided=False))
    nest(model, state, inner=1, outer=0, shrink=0.4, shift=(4.0, 1.0))
    forces, inside = escape_forces(model, state)
    first, outline = model.slice_first_vertex.numpy(), model.slice_boundary_count.numpy()
    for b in slices_of(model, 1):
        assert np.all(inside[first[b] : first[b] + outline[b]] == 0)
    assert np.all(forces == 0.0)


def guided_and_unguided(scene):
    model, state, _ = build_model(scene)
    guided = model.guided_elements.numpy()
    unguided = sorted(set(range(model.element_count)) - set(guided.tolist()))
    return model, state, int(guided[0]), unguided[0]


def test_the_push_waits_for_its_share_of_the_outline():
    # The guided element at full size, slid toward the unguided one until some of its outline
    # vertices lie inside (a grazing overlap): no push below the share threshold; from it on, the
    # guided slice is pushed out and the unguided one away.
    scene = small_scene(count=1, slices=4, guided=True)
    for distance in np.arange(30.0, 5.0, -0.25):  # box units between the centroids
        model, state, g, u = guided_and_unguided(scene)
        nest(model, state, inner=g, outer=u, shrink=1.0, shift=(distance, 0.0))
        _, inside = escape_forces(model, state)
        first, outline = model.slice_first_vertex.numpy(), model.slice_boundary_count.numpy()
        shares = np.array([np.mean(inside[first[b] : first[b] + outline[b]] == u) for b in slices_of(model, g)])
        if shares.max() > 0.0:
            break
    assert 0.0 < shares.max() <= 0.25, shares
    forces, _ = escape_forces(model, state, min_share=shares.max() + 0.01)
    assert np.all(forces == 0.0)
    forces, _ = escape_forces(model, state, min_share=shares.max())
    positions = state.positions.numpy()
    for a, b, share in zip(slices_of(model, u), slices_of(model, g), shares):
        for s, away_from in ((b, a), (a, b)):
            got = slice_forces(model, forces, s)
            if share < shares.max():
                assert np.all(got == 0.0)
                continue
            push, _ = expected_push(model, positions, inside, s, away_from, b, element=u)
            np.testing.assert_allclose(got[:, :2], np.broadcast_to(push, got[:, :2].shape), rtol=1e-4, atol=1e-4)


def test_a_slice_a_guided_one_lies_in_makes_way():
    model, state, g, u = guided_and_unguided(small_scene(count=1, slices=4, guided=True))
    assert len(model.guided_elements.numpy()) == 2 and model.element_count == 3
    nest(model, state, inner=g, outer=u, shrink=0.4, shift=(-3.0, 2.0))
    forces, inside = escape_forces(model, state)
    positions = state.positions.numpy()
    for a, b in zip(slices_of(model, u), slices_of(model, g)):
        # The guided slice is pushed out of the unguided one ...
        push, share = expected_push(model, positions, inside, b, a, b, element=u)
        assert share == 1.0
        np.testing.assert_allclose(
            slice_forces(model, forces, b)[:, :2],
            np.broadcast_to(push, (len(slice_forces(model, forces, b)), 2)),
            rtol=1e-4,
            atol=1e-4,
        )
        # ... and the unguided slice around it is pushed away from it, by the guided outline's share inside.
        push, share = expected_push(model, positions, inside, a, b, b, element=u)
        got = slice_forces(model, forces, a)
        np.testing.assert_allclose(got[:, :2], np.broadcast_to(push, got[:, :2].shape), rtol=1e-4, atol=1e-4)
