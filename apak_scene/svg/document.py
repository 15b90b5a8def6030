"""An SVG file's XML, read safely, and what identifies its elements: tag, id and href.

The XML goes through defusedxml: no DTD entity declarations (so no "billion laughs"), no
external entities or external DTD fetching; such files are refused with a `SceneError`, as
is a file that is not well-formed XML or whose root is not `<svg>`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import defusedxml
import defusedxml.ElementTree as DET

from ..errors import SceneError

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"


def parse_svg_xml(path: str):
    """The root `<svg>` element of the file at `path`."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneError(f"cannot read the SVG file: {e.strerror or e}", file=path) from None
    try:
        root = DET.fromstring(data, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except defusedxml.EntitiesForbidden as e:
        if getattr(e, "sysid", None) or getattr(e, "pubid", None):
            what = f"declares the external XML entity {e.name!r}; external entities are not allowed"
        else:
            what = f"declares the XML entity {e.name!r}; entity expansion is not allowed"
        raise SceneError(f"refused: the SVG {what}", file=path) from None
    except defusedxml.ExternalReferenceForbidden:
        raise SceneError("refused: the SVG references external XML entities", file=path) from None
    except defusedxml.DefusedXmlException as e:
        raise SceneError(f"refused unsafe XML: {e}", file=path) from None
    except ET.ParseError as e:
        raise SceneError(f"not a well-formed XML file: {e}", file=path) from None
    except (ValueError, UnicodeError) as e:
        raise SceneError(f"not a readable XML file: {e}", file=path) from None
    if svg_tag(root) != "svg":
        raise SceneError(f"not an SVG file: the root element is <{root.tag}>, not <svg>", file=path)
    return root


def split_tag(tag) -> tuple[str, str]:
    """(namespace, local name) of an element tag; ("#", "") for comments and processing instructions."""
    if not isinstance(tag, str):
        return "#", ""
    if tag.startswith("{"):
        ns, _, local = tag[1:].partition("}")
        return ns, local
    return "", tag


def svg_tag(el) -> str | None:
    """The local name of an SVG element (SVG namespace or none), None for anything else."""
    ns, tag = split_tag(el.tag)
    return tag if ns in (SVG_NS, "") else None


def element_ids(root) -> dict[str, object]:
    """The SVG elements by id, the first in document order winning a repeated id."""
    ids: dict[str, object] = {}
    for el in root.iter():
        if svg_tag(el) is None:
            continue
        eid = el.get("id")
        if eid and eid not in ids:
            ids[eid] = el
    return ids


def href_id(el) -> str:
    """The id a same-document href (`#id`, xlink or plain) points at; "" for any other href."""
    href = el.get(f"{{{XLINK_NS}}}href") or el.get("href") or ""
    href = href.strip()
    return href[1:] if href.startswith("#") else ""
