"""The Blender scene read into a usda_text.SceneSpec: outlines, transforms and colours at every frame.

Every object is evaluated through the depsgraph at each frame of the scene's range, so modifiers,
shape keys, drivers and constraints all count. An outline is the boundary of the evaluated mesh: the
edges of one face each where it has faces (a filled 2D curve, a flat mesh: holes are further
loops), every edge where it has none (an unfilled curve). Each boundary vertex must join exactly two
edges, or the outline is open. Elements are read in their own space (their animation is their
object transform, written as xformOps); the container and the guides' paths in world space.
The frame is put back as it was, whatever happens.
"""

from __future__ import annotations

import math
from collections import Counter

import bpy
from mathutils import Matrix

from .usda_text import ElementSpec, Loops, Outline, SceneSpec, TransformSamples, usd_identifier

GEOMETRY_TYPES = {"CURVE", "MESH"}
FLAT = 1e-5  # out-of-plane spread allowed, relative to the outline's size
SAME = 1e-7  # values closer than this are one value (a static op or outline)


class CaptureError(Exception):
    """The Blender scene cannot be written as an apak scene: one line naming the object."""


def _loops(obj: bpy.types.Object, depsgraph, world: bool) -> Loops:
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        matrix = evaluated.matrix_world.copy() if world else Matrix.Identity(4)
        points = [matrix @ v.co for v in mesh.vertices]
        if mesh.polygons:
            uses = Counter(key for polygon in mesh.polygons for key in polygon.edge_keys)
            edges = [key for key, n in uses.items() if n == 1]
        else:
            edges = [tuple(edge.vertices) for edge in mesh.edges]
    finally:
        evaluated.to_mesh_clear()
    if not edges:
        raise CaptureError(f"'{obj.name}' has no outline: use a closed curve or a flat mesh")
    neighbours: dict[int, list[int]] = {}
    for a, b in edges:
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    for vertex, joined in neighbours.items():
        if len(joined) != 2:
            what = "is open" if len(joined) == 1 else "branches"
            raise CaptureError(f"'{obj.name}' {what} at vertex {vertex}: its outline must be closed loops")
    zs = [points[v].z for v in neighbours]
    size = max(max(p.x for p in points) - min(p.x for p in points), max(p.y for p in points) - min(p.y for p in points))
    if max(zs) - min(zs) > FLAT * max(size, 1e-12):
        space = "the world's" if world else "its own"
        raise CaptureError(f"'{obj.name}' is not flat in {space} XY plane")
    loops, seen = [], set()
    for start in sorted(neighbours):
        if start in seen:
            continue
        # From the lowest vertex towards its lower neighbour: the same walk at every frame while the
        # topology stays, so the points of one loop correspond from key to key.
        loop, previous, vertex = [start], start, min(neighbours[start])
        seen.add(start)
        while vertex != start:
            loop.append(vertex)
            seen.add(vertex)
            previous, vertex = vertex, next(n for n in neighbours[vertex] if n != previous)
        if len(loop) < 3:
            raise CaptureError(f"'{obj.name}' has a loop of {len(loop)} points; a loop needs at least 3")
        loops.append([(points[v].x, points[v].y) for v in loop])
    return loops


def _same(a, b) -> bool:
    return all(abs(x - y) <= SAME * max(1.0, abs(x), abs(y)) for x, y in zip(a, b))


def _outline(obj: bpy.types.Object, by_frame: dict[int, Loops]) -> Outline:
    frames = sorted(by_frame)
    first = by_frame[frames[0]]
    for frame in frames[1:]:
        counts, first_counts = [len(lp) for lp in by_frame[frame]], [len(lp) for lp in first]
        if counts != first_counts:
            raise CaptureError(
                f"'{obj.name}' changes its outline's point count at frame {frame} ({sum(first_counts)} to "
                f"{sum(counts)} points): animate it with shape keys or modifiers that keep the topology"
            )
    flat = [[c for lp in by_frame[f] for p in lp for c in p] for f in frames]
    if all(_same(flat[0], other) for other in flat[1:]):
        return Outline({frames[0]: first})
    return Outline(by_frame)


def _color(obj: bpy.types.Object) -> tuple[float, float, float] | None:
    """The base colour of the object's active material (linear, as Blender holds it)."""
    material = obj.active_material
    if material is None:
        return None
    if material.use_nodes and material.node_tree:
        for node in material.node_tree.nodes:
            if node.type == "BSDF_PRINCIPLED":
                return tuple(node.inputs["Base Color"].default_value[:3])
    return tuple(material.diffuse_color[:3])


def _transform(obj: bpy.types.Object, matrices: dict[int, Matrix], guided: bool) -> TransformSamples:
    frames = sorted(matrices)
    locations, angles, scales, compatible = {}, {}, {}, None
    for frame in frames:
        location, rotation, scale = matrices[frame].decompose()
        euler = rotation.to_euler("XYZ", compatible) if compatible else rotation.to_euler("XYZ")
        compatible = euler  # the closest equivalent angle to the last frame's: no jump from 180 to -180
        if abs(euler.x) > 1e-6 or abs(euler.y) > 1e-6:
            raise CaptureError(f"'{obj.name}' rotates about x or y at frame {frame}: an element rotates about z only")
        locations[frame], angles[frame], scales[frame] = (location.x, location.y), math.degrees(euler.z), scale.xy[:]
    samples = TransformSamples()
    if guided:
        samples.translate = locations  # the guide's targets, one per frame, in the world
    elif not all(_same(locations[frames[0]], v) for v in locations.values()):
        x0, y0 = locations[frames[0]]
        # A library element is placed by the packer: only its motion counts, from where it starts.
        samples.translate = {f: (x - x0, y - y0) for f, (x, y) in locations.items()}
    samples.rotate_z = _animated_or_set(angles, 0.0)
    samples.scale = _animated_or_set(scales, (1.0, 1.0))
    return samples


def _animated_or_set(by_frame: dict, identity):
    """Every frame where the value changes, the one value where it is static and not the identity,
    nothing where it is the identity throughout."""
    as_tuples = {f: v if isinstance(v, tuple) else (v,) for f, v in by_frame.items()}
    first = next(iter(as_tuples.values()))
    if not all(_same(first, v) for v in as_tuples.values()):
        return by_frame
    if _same(first, identity if isinstance(identity, tuple) else (identity,)):
        return {}
    frame = min(by_frame)
    return {frame: by_frame[frame]}


def _geometry_objects(collection: bpy.types.Collection, role: str) -> list[bpy.types.Object]:
    objects = sorted(collection.all_objects, key=lambda o: o.name)
    for obj in objects:
        if obj.type not in GEOMETRY_TYPES:
            raise CaptureError(f"'{obj.name}' in the {role} collection is a {obj.type.lower()}: use curves or meshes")
    return objects


def animation_range(scene: bpy.types.Scene, settings) -> tuple[int, int]:
    """The frames the animation is read from: the settings' animation_frames where set, else the
    scene's frame range."""
    first, last = settings.animation_frames
    return (first, last) if (first, last) != (0, 0) else (scene.frame_start, scene.frame_end)


def capture_scene(context: bpy.types.Context, settings) -> SceneSpec:
    """The scene settings (scene.apak) and the objects they point at, as an apak scene."""
    scene = context.scene
    container = settings.container
    if container is None:
        raise CaptureError("no container: set AnimationPak's Container to a closed curve or a flat mesh")
    if container.type not in GEOMETRY_TYPES:
        raise CaptureError(f"the container '{container.name}' is a {container.type.lower()}: use a curve or a mesh")
    if settings.elements is None:
        raise CaptureError("no elements: set AnimationPak's Elements to a collection of curves or meshes")
    library = _geometry_objects(settings.elements, "elements")
    if not library:
        raise CaptureError(f"no elements: the collection '{settings.elements.name}' holds no objects")
    guides = _geometry_objects(settings.guides, "guides") if settings.guides else []
    for obj in library + guides:
        if obj == container:
            raise CaptureError(f"the container '{obj.name}' is also an element")
    both = sorted(o.name for o in set(library) & set(guides))
    if both:
        raise CaptureError(f"'{both[0]}' is both a library element and a guide")
    first, last = animation_range(scene, settings)
    if last <= first:
        raise CaptureError(f"the frame range {first}..{last} must span at least two frames")

    frames = range(first, last + 1)
    container_loops: dict[int, Loops] = {}
    outlines: dict[str, dict[int, Loops]] = {obj.name: {} for obj in library + guides}
    matrices: dict[str, dict[int, Matrix]] = {obj.name: {} for obj in library + guides}
    frame, subframe = scene.frame_current, scene.frame_subframe
    try:
        for f in frames:
            scene.frame_set(f)
            depsgraph = context.evaluated_depsgraph_get()
            container_loops[f] = _loops(container, depsgraph, world=True)
            for obj in library + guides:
                outlines[obj.name][f] = _loops(obj, depsgraph, world=False)
                matrices[obj.name][f] = obj.evaluated_get(depsgraph).matrix_world.copy()
    finally:
        scene.frame_set(frame, subframe=subframe)

    taken: set[str] = {"Container"}

    def element(obj, guided):
        return ElementSpec(
            name=usd_identifier(obj.name, taken),
            outline=_outline(obj, outlines[obj.name]),
            color=_color(obj),
            transform=_transform(obj, matrices[obj.name], guided),
        )

    fps = scene.render.fps / scene.render.fps_base
    return SceneSpec(
        container=_outline(container, container_loops),
        library=[element(obj, False) for obj in library],
        guides=[element(obj, True) for obj in guides],
        frame_start=first,
        frame_end=last,
        frames_per_second=fps,
        meters_per_unit=scene.unit_settings.scale_length,
        element_count=settings.element_count,
        seed=settings.seed,
        source=bpy.data.filepath or "an unsaved Blender file",
    )
