"""The pass over a stage: find the prims of each kind, run their readers, check the scene as a whole.

Only defined, active prims count (`stage.Traverse()`, instance proxies included): `class`
prims are skipped, but what they hold reaches the prims that `inherits` from them, and
referenced element libraries compose as usual.
"""

from __future__ import annotations

import os

from pxr import Tf, Usd

from ..errors import SceneError
from ..scene import Container, Element, Scene
from .attributes import check_apak_properties
from .container import check_mirror, read_container
from .element import check_element_prims, read_element
from .guide import check_guide_prims, check_loops, read_guide
from .options import check_budget, read_settings
from .schema import CONTAINER_API, ELEMENT_API, GUIDE_API
from .stage import LoadContext, check_composition, open_stage, stage_metadata, tf_message


def load(path) -> Scene:
    """Open, check and convert the stage at `path` into a `Scene`."""
    path = os.fspath(path)
    stage = open_stage(path)
    return load_stage(stage, file=path)


def load_stage(stage: Usd.Stage, file: str = "") -> Scene:
    """Check and convert an open stage (e.g. an in-memory one) into a `Scene`."""
    file = file or stage.GetRootLayer().realPath or stage.GetRootLayer().identifier
    try:
        check_composition(stage, file)
        return read_scene(LoadContext.of(stage, file))
    except SceneError as e:
        raise e.with_file(file) from None
    except Tf.ErrorException as e:
        raise SceneError(f"USD error: {tf_message(e)}", file=file) from None


def read_scene(ctx: LoadContext) -> Scene:
    prims = list(ctx.stage.Traverse(Usd.TraverseInstanceProxies()))
    for prim in prims:
        check_apak_properties(ctx, prim)
    settings_prim, options = read_settings(ctx, prims)
    container = read_container(ctx, [p for p in prims if p.HasAPI(CONTAINER_API)], options)
    check_mirror(ctx, container, options, settings_prim)

    elements = [p for p in prims if p.HasAPI(ELEMENT_API)]
    check_guide_prims(ctx, prims)
    check_element_prims(ctx, elements)
    library = [read_element(ctx, p) for p in elements if not p.HasAPI(GUIDE_API)]
    guide_prims = [p for p in elements if p.HasAPI(GUIDE_API)]
    guides = [read_guide(ctx, p, container) for p in guide_prims]
    check_loops(ctx, guide_prims, guides, options)
    check_field_orientations(ctx, container, library + [g.element for g in guides])

    scene = Scene(
        path=ctx.file,
        container=container,
        library=library,
        guides=guides,
        options=options,
        settings_prim=settings_prim,
        start_time_code=ctx.start,
        end_time_code=ctx.end,
        **stage_metadata(ctx),
    )
    check_budget(ctx, scene)
    check_library_drawable(ctx, scene)
    return scene


def check_field_orientations(ctx: LoadContext, container: Container, elements: list[Element]) -> None:
    """Elements oriented by the field need a container with one."""
    if container.orientation_field == "none":
        for e in elements:
            if e.orientation == "field":
                raise ctx.error(
                    f'is "field", but the container {container.prim_path} has no apak:container:orientationField',
                    e.prim_path,
                    "apak:element:orientation",
                )


def check_library_drawable(ctx: LoadContext, scene: Scene) -> None:
    """Options that draw unguided elements need a library element of non-zero weight."""
    options, library = scene.options, scene.library
    if options.element_count > 0 or options.density > 0:
        if not library:
            which = "elementCount" if options.element_count > 0 else "density"
            raise ctx.error(
                f"asks for unguided elements but the scene has no library element (a prim with {ELEMENT_API} "
                f"and without {GUIDE_API})",
                scene.settings_prim,
                f"apak:option:{which}",
            )
        if sum(e.weight for e in library) <= 0:
            raise ctx.error(
                "every library element has weight 0, so none can be drawn",
                library[0].prim_path,
                "apak:element:weight",
            )
