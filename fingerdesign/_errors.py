"""Exceptions of fingerdesign: one root, ValueError subclasses for bad designs."""

from __future__ import annotations

__all__ = ["DesignError", "FingerDesignError", "SectionError"]


class FingerDesignError(Exception):
    """Root of every error fingerdesign raises on purpose."""


class DesignError(FingerDesignError, ValueError):
    """A bad design: the message names the field, its value and its unit."""


class SectionError(FingerDesignError, RuntimeError):
    """OCCT returned no, or only part of, a cross-section (the message names the plane)."""
