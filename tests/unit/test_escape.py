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


def unit_push(model, positions, s: int, away_from_slice: int) -> np.ndarray:
    """k_penetration x mean outline radius of slice s, along the unit vector from slice
    `away_from_slice`'s centroid to s's: the push of a share of 1."""
    first, count = model.slice_first_vertex.numpy(), model.slice_vertex_count.numpy()
    outline = model.slice_boundary_count.numpy()

    def centroid(k):
        return positions[first[k] : first[k] + count[k], :2].mean(axis=0)

    ring = positions[first[s] : first[s] + outline[s], :2]
    radius = np.linalg.norm(ring - centroid(s), axis=1).mean()
    away = centroid(s) - centroid(away_from_slice)
    return model.options.k_penetration * radius * away / np.linalg.norm(away)


def outline_share(model, inside, s: int, element: int) -> float:
    """The share of slice s's outline vertices inside `element`."""
    first, outline = model.slice_first_vertex.numpy()[s], model.slice_boundary_count.numpy()[s]
    return float(np.mean(inside[first : first + outline] == element))


def expected_push(model, positions, inside, s: int, away_from_slice: int, share_of_slice: int, element: int):
    """unit_push of slice s away from `away_from_slice` x the share of slice `share_of_slice`'s
    outline inside `element`, and that share."""
    share = outline_share(model, inside, share_of_slice, element)
    return unit_push(model, positions, s, away_from_slice) * share, share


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


def crowd_push(model, positions, inside, a: int, b: int, u: int, g: int, min_share: float) -> np.ndarray:
    """The push on unguided slice a beside guided slice b of the same index: away from b, by the
    share of b's outline inside u (from min_share on) plus the share of a's outline inside g."""
    guided_share = outline_share(model, inside, b, u)
    share = (guided_share if guided_share >= min_share else 0.0) + outline_share(model, inside, a, g)
    return unit_push(model, positions, a, b) * share


def test_the_push_waits_for_its_share_of_the_outline():
    # The guided element at full size, slid toward the unguided one until some of its outline
    # vertices lie inside (a grazing overlap): below the share threshold the guided slice gets no
    # push, from it on it is pushed out; the unguided one makes way by the guided outline's share
    # inside it (from the threshold on) and by its own outline's share inside the guided one.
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
    positions = state.positions.numpy()
    for min_share in (shares.max() + 0.01, shares.max()):
        forces, _ = escape_forces(model, state, min_share=min_share)
        for a, b, share in zip(slices_of(model, u), slices_of(model, g), shares):
            got = slice_forces(model, forces, b)
            if share < min_share:
                assert np.all(got == 0.0)
            else:
                push, _ = expected_push(model, positions, inside, b, a, b, element=u)
                np.testing.assert_allclose(got[:, :2], np.broadcast_to(push, got[:, :2].shape), rtol=1e-4, atol=1e-4)
            got = slice_forces(model, forces, a)
            push = crowd_push(model, positions, inside, a, b, u, g, min_share)
            np.testing.assert_allclose(got[:, :2], np.broadcast_to(push, got[:, :2].shape), rtol=1e-4, atol=1e-4)
    # The grazing overlap puts crowd vertices inside the guided slice too: that share alone moves it.
    own = [np.mean(inside[first[a] : first[a] + outline[a]] == g) for a in slices_of(model, u)]
    assert max(own) > 0.0


def test_a_crowd_slice_partly_inside_a_guided_one_makes_way_by_that_share():
    # The unguided element shrunk and set half over the guided one: some of its outline lies inside
    # the guided slice, none of the guided outline inside it (below any share threshold).
    model, state, g, u = guided_and_unguided(small_scene(count=1, slices=4, guided=True))
    nest(model, state, inner=u, outer=g, shrink=0.3, shift=(9.0, 0.0))
    forces, inside = escape_forces(model, state)
    positions = state.positions.numpy()
    first, outline = model.slice_first_vertex.numpy(), model.slice_boundary_count.numpy()
    moved = 0
    for a, b in zip(slices_of(model, u), slices_of(model, g)):
        assert np.mean(inside[first[b] : first[b] + outline[b]] == u) < ESCAPE_SHARE
        own = np.mean(inside[first[a] : first[a] + outline[a]] == g)
        got = slice_forces(model, forces, a)
        push = crowd_push(model, positions, inside, a, b, u, g, ESCAPE_SHARE)
        np.testing.assert_allclose(got[:, :2], np.broadcast_to(push, got[:, :2].shape), rtol=1e-4, atol=1e-4)
        if own > 0.0:
            moved += 1
            centre_a = positions[first[a] : first[a] + model.slice_vertex_count.numpy()[a], :2].mean(axis=0)
            centre_b = positions[first[b] : first[b] + model.slice_vertex_count.numpy()[b], :2].mean(axis=0)
            assert np.dot(got[0, :2], centre_a - centre_b) > 0.0  # away from the guided slice
    assert moved > 0


def test_a_slice_a_guided_one_lies_in_makes_way():
    model, state, g, u = guided_and_unguided(small_scene(count=1, slices=4, guided=True))
    assert len(model.guided_elements.numpy()) == 2 and model.element_count == 3
    flags = np.zeros(3, np.int32)
    flags[model.guided_elements.numpy()] = 1
    np.testing.assert_array_equal(model.element_guided.numpy(), flags)  # growth's per-element view of the same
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
