"""Fitting closed polylines with cubic Bézier segments at fixed breakpoints, within a bound at every key."""

from __future__ import annotations

import numpy as np

from exporters.bezier_fit import CORNER_DEGREES, fit_loop, fit_segment, turning_degrees


def circle(n, radius=100.0, center=(0.0, 0.0)):
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


def sampled_curve(vertices, in_tangents, out_tangents, per_segment=400) -> np.ndarray:
    """Points along the closed Bézier loop, evaluated here by de Casteljau's construction."""
    p0, p3 = vertices, np.roll(vertices, -1, axis=0)
    p1, p2 = p0 + out_tangents, p3 + np.roll(in_tangents, -1, axis=0)
    t = np.linspace(0.0, 1.0, per_segment)[None, :, None]
    a, b, c = (
        p0[:, None] + t * (p1 - p0)[:, None],
        p1[:, None] + t * (p2 - p1)[:, None],
        p2[:, None] + t * (p3 - p2)[:, None],
    )
    d, e = a + t * (b - a), b + t * (c - b)
    return (d + t * (e - d)).reshape(-1, 2)


def distance_to_curve(points, curve) -> np.ndarray:
    """Each point's distance to the polyline through the (dense) curve samples, closed."""
    a, b = curve, np.roll(curve, -1, axis=0)
    ab = b - a
    w = np.clip(((points[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
    nearest = a[None] + w[..., None] * ab[None]
    return np.sqrt(((points[:, None] - nearest) ** 2).sum(-1)).min(axis=1)


def test_a_circle_takes_a_few_segments_within_the_budget():
    points = circle(96)[None]
    budget = 0.05
    fit = fit_loop(points, budget)
    assert len(fit.breakpoints) <= 8  # a cubic per eighth of a circle is far inside 0.05 at r = 100
    assert fit.error <= budget
    curve = sampled_curve(fit.vertices[0], fit.in_tangents[0], fit.out_tangents[0])
    assert distance_to_curve(points[0], curve).max() <= budget + 1e-6
    # The breakpoints are vertices of the polyline, and the segments' tangents are not zero.
    np.testing.assert_array_equal(fit.vertices[0], points[0][fit.breakpoints])
    assert np.abs(fit.out_tangents).max() > 1.0
    # A tighter budget needs more segments; none gives the polyline back.
    assert len(fit_loop(points, 1e-4).breakpoints) > len(fit.breakpoints)
    none = fit_loop(points, 0.0)
    assert len(none.breakpoints) == 96 and not np.abs(none.out_tangents).any()


def test_the_bound_holds_at_every_key_and_between_keys():
    """A loop that moves and turns into an ellipse and a wobble: one set of breakpoints for every
    key, every key's vertices within the budget of its curve, and the curve a player interpolates
    halfway between two keys within it of the polyline interpolated there."""
    base = circle(80, 60.0)
    angle = np.arctan2(base[:, 1], base[:, 0])
    keys = np.stack(
        [
            base * [1.0 + 0.4 * k, 1.0 - 0.1 * k] + [10.0 * k, -5.0 * k] + 3.0 * k * np.sin(3 * angle)[:, None]
            for k in range(4)
        ]
    )
    budget = 0.05
    fit = fit_loop(keys, budget)
    assert fit.vertices.shape[0] == 4 and 8 < len(fit.breakpoints) < 80
    for k in range(4):
        curve = sampled_curve(fit.vertices[k], fit.in_tangents[k], fit.out_tangents[k])
        assert distance_to_curve(keys[k], curve).max() <= budget + 1e-6, k
        np.testing.assert_array_equal(fit.vertices[k], keys[k][fit.breakpoints])
    for k in range(3):
        half = [
            0.5 * (getattr(fit, name)[k] + getattr(fit, name)[k + 1])
            for name in ("vertices", "in_tangents", "out_tangents")
        ]
        curve = sampled_curve(*half)
        assert distance_to_curve(0.5 * (keys[k] + keys[k + 1]), curve).max() <= budget + 1e-6, k


def test_a_sharp_corner_stays_a_breakpoint():
    """A circle with one vertex pulled out to a spike: the spike's tip is a breakpoint even with a
    budget loose enough to round it over, and the fit still holds everywhere else."""
    points = circle(64, 50.0)
    points[10] *= 1.3
    turns = turning_degrees(points[None])
    assert turns[10] > CORNER_DEGREES and (np.delete(turns, [9, 10, 11]) < CORNER_DEGREES).all()
    for budget in (0.05, 50.0):
        fit = fit_loop(points[None], budget)
        assert 10 in fit.breakpoints, budget
    fit = fit_loop(points[None], 0.05)
    curve = sampled_curve(fit.vertices[0], fit.in_tangents[0], fit.out_tangents[0])
    assert distance_to_curve(points, curve).max() <= 0.05 + 1e-6
    # A square of many vertices along its sides: its four corners, and a straight segment per side.
    side = np.linspace(0.0, 1.0, 10, endpoint=False)[:, None]
    corners = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    square = np.concatenate([c + side * (np.roll(corners, -1, axis=0)[i] - c) for i, c in enumerate(corners)])
    fit = fit_loop(square[None], 0.01)
    assert sorted(fit.breakpoints.tolist()) == [0, 10, 20, 30]
    curve = sampled_curve(fit.vertices[0], fit.in_tangents[0], fit.out_tangents[0])
    assert distance_to_curve(square, curve).max() <= 0.01


def rounded_rectangle(width=380.0, height=280.0, radius=60.0, per_corner=8):
    """The outline of examples/lottie_icons.usda's container: quarter arcs of a few vertices each,
    joined by straight sides of one edge, far longer than the arcs' edges."""
    corners = [(width - radius, height - radius), (radius, height - radius), (radius, radius), (width - radius, radius)]
    points = []
    for k, (cx, cy) in enumerate(corners):
        a = np.linspace(0.5 * np.pi * k, 0.5 * np.pi * (k + 1), per_corner + 1)
        points.append(np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)]))
    return np.concatenate(points)


def test_a_long_straight_side_between_clustered_vertices_stays_straight():
    """A segment held only at its vertices may bow across a side with no vertex along it (the
    Lottie container drawn as a bone, 60 px in from its straight sides). Every curve point lies
    within the budget of the polyline, not only every vertex within it of the curve."""
    points = rounded_rectangle()
    for budget in (0.5, 2.0):
        fit = fit_loop(points[None], budget)
        assert len(fit.breakpoints) < len(points) and fit.error <= budget
        curve = sampled_curve(fit.vertices[0], fit.in_tangents[0], fit.out_tangents[0])
        assert distance_to_curve(points, curve).max() <= budget + 1e-6
        dense_polyline = sampled_curve(points, np.zeros_like(points), np.zeros_like(points), 100)
        assert distance_to_curve(curve, dense_polyline).max() <= budget + 1e-6, budget


def test_a_segment_of_two_edges_far_from_the_origin_stays_near_its_polyline():
    """Two edges leave the two inner control points undecided by the one vertex between them: the
    least-squares solution nearest the straight segment, not the one nearest the origin (whose
    tangents reached out 245 units and drew spikes off a flapping bird's wing in rlottie)."""
    points = np.array([[[400.0, 300.0], [401.9, 300.4], [402.2, 300.6]]])
    first, second, error = fit_segment(points)
    assert error < 1e-9
    chord = np.linalg.norm(points[0, -1] - points[0, 0])
    for control in (first[0], second[0]):
        assert np.linalg.norm(control - points[0, 0]) < chord and np.linalg.norm(control - points[0, -1]) < chord
    # A whole loop with such short pairs of edges (a wing's tip), far from the origin: every
    # curve point within a fraction of an edge of the polyline.
    loop = circle(40, 30.0, center=(500.0, 300.0))
    loop = np.insert(
        loop,
        np.arange(0, 40, 5) + 1,
        loop[np.arange(0, 40, 5)] + 0.15 * (loop[np.arange(1, 40, 5)] - loop[np.arange(0, 40, 5)]),
        axis=0,
    )
    fit = fit_loop(loop[None], 0.05)
    curve = sampled_curve(fit.vertices[0], fit.in_tangents[0], fit.out_tangents[0])
    dense_polyline = sampled_curve(loop, np.zeros_like(loop), np.zeros_like(loop), 50)
    edge = np.median(np.linalg.norm(np.roll(loop, -1, axis=0) - loop, axis=1))
    assert distance_to_curve(curve, dense_polyline).max() < 0.1 * edge
