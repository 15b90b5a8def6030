"""Typed, validated reads of a prim's attributes, shared by every reader.

Every `apak:` property must be one of the schema's, of the schema's type (float for double
and string for token are accepted), on a prim that applies its schema, finite, in range,
and not time-sampled (except where animation is meant: points and xformOps). Unknown
`Apak...API` names in `apiSchemas` are errors too, to catch typos.

Coordinates, after transforms, and transform values are finite and at most MAX_COORDINATE
in magnitude.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
from pxr import Sdf, Usd

from .schema import SCHEMAS, schema_definition
from .stage import LoadContext

# Coordinates (scene units, after transforms) beyond this are refused: their squares and the packed
# stage's float32 points would overflow long before, and no real scene is a billion units wide.
MAX_COORDINATE = 1e9

# Authored type names accepted for each schema type (the schema's own first).
COMPATIBLE_TYPES = MappingProxyType(
    {
        "double": frozenset({"double", "float", "half"}),
        "float": frozenset({"float", "double", "half"}),
        "int": frozenset({"int", "int64"}),
        "bool": frozenset({"bool"}),
        "token": frozenset({"token", "string"}),
        "asset": frozenset({"asset"}),
        "float3[]": frozenset({"float3[]", "double3[]", "point3f[]", "point3d[]", "vector3f[]", "vector3d[]"}),
        "float[]": frozenset({"float[]", "double[]"}),
        "float2[]": frozenset({"float2[]", "double2[]", "half2[]"}),
        "int2": frozenset({"int2"}),
    }
)


def is_finite(a) -> bool:
    return bool(np.all(np.isfinite(np.asarray(a, dtype=np.float64))))


def authored_specs(prim: Usd.Prim, name: str) -> list[Sdf.PropertySpec]:
    """Every authored opinion on property `name`, strongest first."""
    out = []
    for ps in prim.GetPrimStack():
        spec = ps.properties.get(name)
        if spec is not None:
            out.append(spec)
    return out


def check_magnitude(ctx: LoadContext, a: np.ndarray, prim, attribute: str, when: str = "") -> None:
    """Finite values (checked before) no larger than MAX_COORDINATE in magnitude."""
    a = np.asarray(a, dtype=np.float64)
    big = float(np.max(np.abs(a))) if a.size else 0.0
    if not big <= MAX_COORDINATE:
        raise ctx.error(f"has values beyond {MAX_COORDINATE:g} in magnitude{when} (largest {big:.3g})", prim, attribute)


def check_type(ctx: LoadContext, prim: Usd.Prim, name: str, allowed: tuple[str, ...]) -> None:
    """Every authored opinion on attribute `name` has one of the `allowed` type names.

    USD reports the schema's type for a built-in attribute whatever was authored, and
    hands back the authored value (a string for `string points = "..."`), so the specs
    are what tells a wrong type."""
    for spec in authored_specs(prim, name):
        if not isinstance(spec, Sdf.AttributeSpec):
            raise ctx.error(f"must be an attribute of type {allowed[0]}, not a relationship", prim, name)
        got = str(spec.typeName)
        if got not in allowed:
            raise ctx.error(f"has type {got}, expected {allowed[0]}", prim, name)


def typed_value(ctx: LoadContext, prim: Usd.Prim, name: str, allow_samples: bool = False):
    """The composed value of schema attribute `name`, with its authored type checked."""
    schema = ctx.properties[name]
    expected = str(schema_definition(schema).GetSchemaAttributeSpec(name).typeName)
    # The schema's own type first: it is the one the error names.
    check_type(ctx, prim, name, (expected, *sorted(COMPATIBLE_TYPES.get(expected, {expected}) - {expected})))
    attr = prim.GetAttribute(name)
    if not allow_samples and attr.GetNumTimeSamples() > 0:
        raise ctx.error("must not be time-sampled (animated); author a default value", prim, name)
    value = attr.Get()
    if value is None:
        value = schema_definition(schema).GetAttributeFallbackValue(name)
    return value


def number(ctx: LoadContext, prim: Usd.Prim, name: str, kind: type, *, lo=None, lo_open=False, hi=None):
    """A schema int or float attribute (`kind`), finite and within [lo, hi] (lo excluded if `lo_open`)."""
    v = typed_value(ctx, prim, name)
    if kind is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ctx.error(f"must be an integer, got {v!r}", prim, name)
        v = int(v)
    else:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ctx.error(f"must be a number, got {v!r}", prim, name)
        v = float(v)
        if not math.isfinite(v):
            raise ctx.error(f"must be finite, got {v}", prim, name)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ctx.error(f"must be {'>' if lo_open else '>='} {lo}, got {v}", prim, name)
    if hi is not None and v > hi:
        raise ctx.error(f"must be <= {hi}, got {v}", prim, name)
    return v


def flag(ctx: LoadContext, prim: Usd.Prim, name: str) -> bool:
    """A schema bool attribute."""
    v = typed_value(ctx, prim, name)
    if not isinstance(v, bool):
        raise ctx.error(f"must be a bool, got {v!r}", prim, name)
    return v


def choice(ctx: LoadContext, prim: Usd.Prim, name: str, allowed: tuple[str, ...]) -> str:
    """A schema token attribute, one of `allowed` (the schema's allowedTokens)."""
    v = typed_value(ctx, prim, name)
    if v not in allowed:
        raise ctx.error(f"must be one of {', '.join(allowed)}, got {v!r}", prim, name)
    return v


def check_apak_properties(ctx: LoadContext, prim: Usd.Prim) -> None:
    """Only known Apak API schemas, and only schema `apak:` properties on prims that apply their schema."""
    listop = prim.GetMetadata("apiSchemas")
    if listop is not None:
        items = set(listop.ApplyOperations([]) or []) | set(listop.prependedItems) | set(listop.appendedItems)
        for s in sorted(items):
            if s.lower().startswith("apak") and s not in SCHEMAS:
                raise ctx.error(f"unknown API schema '{s}' (known: {', '.join(SCHEMAS)})", prim, "apiSchemas")
    for name in prim.GetAuthoredPropertyNames():
        if not name.startswith("apak:"):
            continue
        schema = ctx.properties.get(name)
        if schema is None:
            raise ctx.error("unknown attribute in the apak: namespace (not in the Apak schema; a typo?)", prim, name)
        if not prim.HasAPI(schema):
            raise ctx.error(f"belongs to {schema}, which this prim does not apply", prim, name)
