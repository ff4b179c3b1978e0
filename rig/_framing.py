"""The one checksum both wire formats use: the XOR of a line's bytes (Marlin, the sensor)."""

from __future__ import annotations

__all__ = ["xor8"]


def xor8(body: str) -> int:
    """XOR of every byte of ``body`` (ASCII): Marlin's ``*checksum``, the sensor's ``*XX``."""
    check = 0
    for ch in body.encode("ascii", "replace"):
        check ^= ch
    return check
