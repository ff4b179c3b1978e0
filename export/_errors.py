"""Exceptions of export: one root; bad input is a ValueError, write failures an OSError."""

from __future__ import annotations

__all__ = ["ExportError", "ExportParameterError", "MeshDefect", "WriteError"]


class ExportError(Exception):
    """Root of every error export raises on purpose."""


class ExportParameterError(ExportError, ValueError):
    """Bad input (tolerance, format, ...): names the parameter, its value and unit."""


class MeshDefect(ExportError, ValueError):
    """A part's mesh failed a check; ``part`` and ``defect`` say which and why.

    Parameters
    ----------
    part : str
        The part's name.
    defect : str
        What is wrong with its mesh.
    """

    def __init__(self, part: str, defect: str) -> None:
        super().__init__(f"part {part!r}: {defect}; nothing was written")
        self.part = part
        self.defect = defect

    def __reduce__(self):  # as it was made (pickled across processes)
        return (type(self), (self.part, self.defect))


class WriteError(ExportError, OSError):
    """A file could not be written; the message names the path and the reason."""
