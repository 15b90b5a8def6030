"""What DCC apps and renderers need of a packed stage beyond its data: model kinds, an
orthographic top camera, UsdPreviewSurface materials and the container as a filled mesh
(docs/packed_stage.md)."""

from __future__ import annotations

import numpy as np
import shapely
import triangle as tr
from shapely.geometry import Polygon

from apak_scene.names import unique_name  # isort: skip
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdShade, Vt  # isort: skip

from exporters.usd_stage.layout import (
    CAMERA,
    CAMERA_HEIGHT,
    CAMERA_MARGIN,
    CONTAINER_FILL_COLOR,
    CONTAINER_MESH,
    CONTAINER_MESH_DEPTH,
    ELEMENTS,
    MATERIALS,
    ROOT,
)
from exporters.usd_stage.values import set_point_samples


def author_kinds(stage: Usd.Stage, element_paths: list[str]) -> None:
    """/Packing an assembly of component elements. /Packing/Elements is a group between them:
    a component counts as a model only when every prim above it is a group or an assembly."""
    Usd.ModelAPI(stage.GetPrimAtPath(ROOT)).SetKind(Kind.Tokens.assembly)
    Usd.ModelAPI(stage.GetPrimAtPath(ELEMENTS)).SetKind(Kind.Tokens.group)
    for path in element_paths:
        Usd.ModelAPI(stage.GetPrimAtPath(path)).SetKind(Kind.Tokens.component)


def author_camera(stage: Usd.Stage, lo: np.ndarray, hi: np.ndarray, time_scale: float) -> UsdGeom.Camera:
    """An orthographic camera over the centre of the box lo..hi (the container's), looking down -z
    with +y up, its apertures the box plus CAMERA_MARGIN of the larger side all round. It stands
    above the spacetime guides (which reach z = time_scale) and clips nothing down to the
    container mesh just below z = 0."""
    side = float(max(hi - lo))
    margin = CAMERA_MARGIN * side
    width, height = (hi - lo) + 2.0 * margin
    centre = 0.5 * (lo + hi)
    camera = UsdGeom.Camera.Define(stage, CAMERA)
    camera.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    # An orthographic aperture is in tenths of a scene unit (GfCamera's APERTURE_UNIT).
    camera.CreateHorizontalApertureAttr(float(width / Gf.Camera.APERTURE_UNIT))
    camera.CreateVerticalApertureAttr(float(height / Gf.Camera.APERTURE_UNIT))
    z = CAMERA_HEIGHT * time_scale
    camera.CreateClippingRangeAttr(Gf.Vec2f(0.1 * time_scale, z + time_scale))
    camera.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(float(centre[0]), float(centre[1]), z))
    return camera


class Materials:
    """One UsdPreviewSurface material per colour under /Packing/Materials, made on first use and
    named after the colour (Color_rrggbb of its linear value), so elements of one colour share one."""

    def __init__(self, stage: Usd.Stage):
        self.stage = stage
        self.by_color: dict[tuple, UsdShade.Material] = {}
        self.names: set[str] = set()
        UsdGeom.Scope.Define(stage, MATERIALS)

    def of(self, color) -> UsdShade.Material:
        rgb = tuple(float(c) for c in np.asarray(color, dtype=np.float32).reshape(3))
        if rgb not in self.by_color:
            hex_rgb = "".join(f"{round(min(max(c, 0.0), 1.0) * 255):02x}" for c in rgb)
            path = f"{MATERIALS}/{unique_name('Color_' + hex_rgb, self.names, first_suffix=2)}"
            material = UsdShade.Material.Define(self.stage, path)
            shader = UsdShade.Shader.Define(self.stage, f"{path}/PreviewSurface")
            shader.CreateIdAttr("UsdPreviewSurface")
            shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*rgb))
            # Flat artwork: matte, so that a highlight does not wash out its colour.
            shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(1.0)
            material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
            self.by_color[rgb] = material
        return self.by_color[rgb]

    def bind_fill(self, mesh: UsdGeom.Mesh, face_colors: np.ndarray, mean_color) -> None:
        """Bind the mesh to the material of `mean_color`; a mesh of several face colours also gets
        one face subset per colour (a partition) bound to that colour's material, so renderers
        show each part in its own colour and the mean is what a reader of the mesh alone sees."""
        binding = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
        binding.Bind(self.of(mean_color))
        colors = np.asarray(face_colors, dtype=np.float32).reshape(-1, 3)
        distinct, which = np.unique(colors, axis=0, return_inverse=True)
        if len(distinct) < 2:
            return
        for k, color in enumerate(distinct):
            material = self.of(color)
            faces = Vt.IntArray.FromNumpy(np.flatnonzero(which.reshape(-1) == k).astype(np.int32))
            subset = binding.CreateMaterialBindSubset(material.GetPrim().GetName(), faces, UsdGeom.Tokens.face)
            UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(material)
        binding.SetMaterialBindSubsetsFamilyType(UsdGeom.Tokens.partition)


def author_container_mesh(
    stage: Usd.Stage, outer: np.ndarray, holes: list[np.ndarray], side: float, materials: Materials, samples=None
) -> UsdGeom.Mesh:
    """The container's region (holes left out) as a triangle mesh a renderer can fill, a little
    below z = 0 (CONTAINER_MESH_DEPTH of its larger side) so the elements at z = 0 draw over it.

    `samples`, for an animated container: [(time code, [outer, *holes]), ...], its loops at each
    time sample, point for point like `outer` and `holes`. The mesh keeps the triangulation of
    `outer` and `holes` and moves its points with the loops, one topology for the whole animation
    as DCC importers want it; it stays static where the triangulation added points of its own."""
    points, triangles = triangulate_region(outer, holes)
    z = -CONTAINER_MESH_DEPTH * side
    mesh = UsdGeom.Mesh.Define(stage, CONTAINER_MESH)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(triangles)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(triangles.reshape(-1).astype(np.int32)))
    points_attr, extent_attr = mesh.CreatePointsAttr(), mesh.CreateExtentAttr()
    # Triangle keeps the input vertices first and in order, so point k is loop vertex k.
    if samples is not None and len(points) == len(outer) + sum(len(h) for h in holes):
        codes, loops = zip(*samples)
        set_point_samples(points_attr, extent_attr, loops, codes, 0.0, z)
    else:
        set_point_samples(points_attr, extent_attr, [[points]], None, 0.0, z)
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([CONTAINER_FILL_COLOR]))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(materials.of(CONTAINER_FILL_COLOR))
    return mesh


def triangulate_region(outer: np.ndarray, holes: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """A constrained triangulation of the loops' vertices (Triangle 'pQ', no points added), with
    the triangles outside `outer` or inside a hole dropped: (points (N, 2), counter-clockwise
    triangles (M, 3))."""
    loops = [np.asarray(lp, dtype=np.float64).reshape(-1, 2) for lp in (outer, *holes)]
    starts = np.cumsum([0] + [len(lp) for lp in loops[:-1]])
    segments = np.vstack(
        [
            np.column_stack([start + np.arange(len(lp)), start + (np.arange(len(lp)) + 1) % len(lp)])
            for start, lp in zip(starts, loops)
        ]
    )
    out = tr.triangulate({"vertices": np.vstack(loops), "segments": segments}, "pQ")
    points = np.asarray(out["vertices"], dtype=np.float64)
    triangles = np.asarray(out.get("triangles", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    centroids = points[triangles].mean(axis=1)
    inside = shapely.contains_xy(Polygon(loops[0], loops[1:]), centroids[:, 0], centroids[:, 1])
    return points, triangles[inside]
