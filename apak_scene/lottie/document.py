"""A Lottie file read and checked before anything is drawn from it.

A `.json` file is the animation itself; a `.lottie` file is a dotLottie archive (a zip whose
`manifest.json` names its animations, each under `a/<id>.json`, or `animations/<id>.json` in
version 1 archives), of which the first animation is read. The JSON must parse with every
number finite (JSON has no NaN or infinity, but Python's parser takes them, and 1e999 overflows),
follow the Lottie specification's JSON schema (the `lottie-specs` package's, checked with
`jsonschema`), and span a sane number of frames. Every refusal is one `SceneError` naming the file.
"""

from __future__ import annotations

import functools
import json
import math
import os
import zipfile

from ..errors import SceneError

MAX_FILE_BYTES = 64 * 2**20
MAX_FRAMES = 100_000  # op - ip: a longer animation is a broken file, not a loop to pack
# Arrays of numeric vectors (a path's vertices and tangents) longer than this are checked here, item by
# item, and the schema sees their first items only: jsonschema takes seconds per megabyte of them.
_SCHEMA_VECTORS_SEEN = 4


class _NonFinite(ValueError):
    pass


def _refuse_constant(name: str):
    raise _NonFinite(name)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NonFinite(text)
    return value


@functools.lru_cache(maxsize=1)
def _schema_validator():
    """The Lottie specification's schema, compiled once: checking a file then costs milliseconds."""
    import jsonschema
    import lottie_specs

    schema = lottie_specs.load_specs()
    return jsonschema.Draft202012Validator(schema)


def _read_text(path: str) -> str:
    if not os.path.isfile(path):
        raise SceneError("the Lottie file does not exist", file=path)
    size = os.path.getsize(path)
    if size > MAX_FILE_BYTES:
        raise SceneError(
            f"the file is {size / 2**20:.1f} MiB; at most {MAX_FILE_BYTES // 2**20} MiB is read", file=path
        )
    if path.lower().endswith(".lottie"):
        return _read_dotlottie(path)
    with open(path, "rb") as f:
        data = f.read()
    return _decode(data, path)


def _decode(data: bytes, path: str) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SceneError(f"not UTF-8 text (byte {exc.start})", file=path) from None


def _read_dotlottie(path: str) -> str:
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "manifest.json" not in names:
                raise SceneError("a dotLottie archive needs a manifest.json", file=path)
            try:
                manifest = json.loads(archive.read("manifest.json"))
                first = manifest["animations"][0]["id"]
            except (ValueError, KeyError, IndexError, TypeError):
                raise SceneError("the dotLottie manifest names no animation", file=path) from None
            for member in (f"a/{first}.json", f"animations/{first}.json"):
                if member in names:
                    if archive.getinfo(member).file_size > MAX_FILE_BYTES:
                        raise SceneError(f"{member} is larger than {MAX_FILE_BYTES // 2**20} MiB", file=path)
                    return _decode(archive.read(member), path)
    except zipfile.BadZipFile:
        raise SceneError("not a dotLottie archive (a .lottie file is a zip)", file=path) from None
    raise SceneError(f"the dotLottie archive has no animation '{first}'", file=path)


def read_document(path: str) -> dict:
    """The animation of a .json or .lottie file as parsed JSON, checked against the Lottie schema."""
    text = _read_text(path)
    if not text.strip():
        raise SceneError("the file is empty", file=path)
    try:
        doc = json.loads(text, parse_constant=_refuse_constant, parse_float=_finite_float)
    except _NonFinite as exc:
        raise SceneError(f"the number {exc} is not finite; Lottie numbers must be", file=path) from None
    except json.JSONDecodeError as exc:
        raise SceneError(f"not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}", file=path) from None
    except RecursionError:
        raise SceneError("the JSON nests too deeply", file=path) from None
    _check_schema(doc, path)
    frames = float(doc["op"]) - float(doc["ip"])
    if not frames > 0:
        raise SceneError(f"op ({doc['op']}) must come after ip ({doc['ip']})", file=path, attribute="op")
    if frames > MAX_FRAMES:
        raise SceneError(f"op - ip is {frames:g} frames; at most {MAX_FRAMES} are read", file=path, attribute="op")
    if not doc["w"] > 0 or not doc["h"] > 0:
        raise SceneError(f"the size {doc['w']} x {doc['h']} is empty", file=path, attribute="w")
    return doc


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _schema_view(node):
    """The document as the schema is checked on: long arrays whose every item is an array of numbers
    (what the schema asks of a path's vertices and tangents) cut to their first items."""
    if isinstance(node, dict):
        return {key: _schema_view(value) for key, value in node.items()}
    if isinstance(node, list):
        if len(node) > _SCHEMA_VECTORS_SEEN and all(
            isinstance(item, list) and all(_is_number(x) for x in item) for item in node
        ):
            return node[:_SCHEMA_VECTORS_SEEN]
        return [_schema_view(item) for item in node]
    return node


def _check_schema(doc, path: str) -> None:
    import jsonschema

    validator = _schema_validator()
    error = jsonschema.exceptions.best_match(validator.iter_errors(_schema_view(doc)))
    if error is None:
        return
    where = "/".join(str(p) for p in error.absolute_path) or "the top level"
    message = " ".join(error.message.split())
    if len(message) > 160:
        message = message[:157] + "..."
    raise SceneError(f"does not follow the Lottie schema at {where}: {message}", file=path)
