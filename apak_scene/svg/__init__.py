"""SVG import: an element's artwork, or a container outline, from an SVG file.

`read_svg_element(path)` turns every filled shape of the drawing into one `VectorPath`
(closed polygon loops, even-odd filled, linear RGB colour); `read_svg_container(path)`
unions the filled shapes into one outer loop with holes. Only the filled geometry counts:
strokes, text, images, clip paths, masks and opacity are not read.

The stages, one module each:

* `document`: the XML, read through defusedxml (unsafe XML refused), and element names;
* `walk`: the tree walked to its filled shapes (groups, nested viewports, `use`, transforms);
* `style`: each element's computed fill and fill rule (attributes, `<style>`, `style=""`);
* `colour`: CSS colour values, and sRGB to linear;
* `syntax`, `transform`: numbers and lengths; transform lists and viewBox mappings;
* `path_data`: path `d` and the basic shapes as subpaths of lines, Béziers and arcs;
* `flatten`: subpaths to polylines within the chord tolerance;
* `fill`: polylines to the region the fill rule paints, and its loops;
* `read`: the entry points, the output frame and the default tolerance.
"""

from __future__ import annotations

from .colour import parse_color
from .fill import fill_region
from .path_data import parse_path_data, tokenize_path
from .read import DEFAULT_RELATIVE_TOLERANCE, MAX_COORDINATE, read_svg_container, read_svg_element
from .transform import parse_transform

__all__ = [
    "DEFAULT_RELATIVE_TOLERANCE",
    "MAX_COORDINATE",
    "read_svg_container",
    "read_svg_element",
    # The stages' parsers, for tests and tools that check one grammar at a time.
    "fill_region",
    "parse_color",
    "parse_path_data",
    "parse_transform",
    "tokenize_path",
]
