"""The default set's scenes carry content only: every option at its default but the element count."""

from dataclasses import fields

import pytest
from pxr import Usd

# benchmarks/ is not an installed package; make it importable however pytest was started.
from apak_scene.load import load  # noqa: E402
from apak_scene.scene import Options  # noqa: E402
from benchmarks import default_set  # noqa: E402

# Two of the cheapest scenes: icons animated by xformOps only, and procedural art with a guide.
CHEAP = {"box_icons": (14, 0), "ring_snake_bird": (18, 1)}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("default_set")
    return {name: default_set.build(name, out) for name in CHEAP}


@pytest.mark.parametrize("name", CHEAP)
def test_every_option_but_the_element_count_is_the_default(written, name):
    options, defaults = load(written[name]).options, Options()
    changed = [f.name for f in fields(Options) if getattr(options, f.name) != getattr(defaults, f.name)]
    assert changed == ["element_count"]
    stage = Usd.Stage.Open(written[name])
    settings = stage.GetDefaultPrim()
    authored = [a.GetName() for a in settings.GetAuthoredAttributes() if a.GetName().startswith("apak:")]
    assert authored == ["apak:option:elementCount"]


@pytest.mark.parametrize("name", CHEAP)
def test_element_and_guide_counts_are_the_modules(written, name):
    scene, built = load(written[name]), default_set.SCENES[name]()
    assert (scene.options.element_count, len(scene.guides)) == CHEAP[name]
    assert (built.options.element_count, len(built.guides)) == CHEAP[name]


def test_an_icon_is_animated_by_its_xform_ops(written):
    elements = {e.name: e for e in load(written["box_icons"]).library}
    bee, owl = elements["bee"], elements["owl"]
    assert bee.is_animated and len(bee.transform.rotate) == 2 and bee.transform.rotate[-1, 1] == 360.0
    assert all(len(p.keys) == 1 for p in bee.paths)  # the icon's outline itself is static
    assert not owl.is_animated
