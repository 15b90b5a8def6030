"""Unique names: one numbering rule for prims, paths and identifiers that must not repeat."""

from __future__ import annotations


def unique_name(base: str, used: set[str], first_suffix: int = 1) -> str:
    """`base`, or `base_N` with the smallest N >= first_suffix not in `used`; the name is added to `used`."""
    name, k = base, first_suffix
    while name in used:
        name, k = f"{base}_{k}", k + 1
    used.add(name)
    return name
