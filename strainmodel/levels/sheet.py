"""The sheet level: the strips as one latex sheet, clamped at its two ends.

Every level below is a string along x per strip; this one is the membrane's height
w(x, y) over the finger's whole footprint (:mod:`strainmodel._sheet`), under a
pretension with a component across the strips (``tension_ratio``, T_y / T_x). It
answers images, not sections: a section has no y, and over a surface constant along
y the sheet is the strips at any tension ratio (and at ratio 0 over any surface), so
``sm.solve`` and ``sm.sweep`` never need it and refuse it by name. The sheet has no
thickness or bending (the taut level, in 2-D).

Under ``auto`` (an image given a ``tension_ratio`` > 0) the strips' image is made
first and the sheet is solved only at the positions where
:func:`strainmodel.sheet_coupling` estimates that it changes them by more than the
tolerance.
"""

from __future__ import annotations

from .._errors import ParameterError, check_finite, fmt
from .._sheet import sheet_image
from . import MembraneLevel, register

__all__ = ["Sheet"]

#: what an image at the sheet level takes besides the scan (the rest are the strips')
SHEET_KEYS = {"level", "clamps", "gauge", "tolerance", "thickness", "pretension", "method",
              "span"}  # fmt: skip


@register
class Sheet(MembraneLevel):
    """The membrane as one sheet under a tension across: images only.

    Examples
    --------
    >>> import strainmodel as sm
    >>> sheet = sm.Level.SHEET.model
    >>> sheet.images, sheet.usable(sm.MembraneParameters(tension_ratio=1.0))
    (True, True)
    >>> sheet.usable(sm.MembraneParameters())  # a section's scene: no y, no sheet
    False
    >>> sm.solve(sm.notch_profile(5.0), sm.Plate([(sm.Semicircle(0.7), 0.0)]), -1.0,
    ...          level="sheet")
    Traceback (most recent call last):
    ...
    strainmodel._errors.ParameterError: level='sheet' needs a finger's footprint ... sections ...
    """

    name = "sheet"
    rank = 3
    needs = (
        "a finger's footprint and a tension across the strips: it answers images "
        "(sm.predict_image(..., level='sheet', tension_ratio=r)), not sections"
    )
    images = True

    def usable(self, membrane) -> bool:
        """Whether the scene is an image's with a tension across, and no thickness."""
        return (
            membrane.tension_ratio is not None
            and membrane.thickness == 0.0
            and membrane.pretension == 0.0
        )

    def image(self, footprint, plate, origin, pitch, nx, ny, offsets, width, placement,
              ratio, scheduler, workers, progress, kw, strips=None):  # fmt: skip
        """:meth:`MembraneLevel.image` at this level: :func:`strainmodel.sheet_image`.

        The sheet at every position (a ``ratio`` of None: 0), or, given ``strips``, only
        where :func:`strainmodel.sheet_coupling` says it changes them; ``kw`` as
        :meth:`check_keywords` passed it (the sheet's are taken, its tolerance 1e-4 by
        default).
        """
        image, _, _ = sheet_image(
            footprint, plate, origin, pitch, nx, ny, offsets, width,
            tension_ratio=0.0 if ratio is None else ratio, clamps=kw.get("clamps"),
            gauge=kw.get("gauge"), placement=placement, span=kw.get("span"),
            tolerance=1e-4 if kw.get("tolerance") is None else kw["tolerance"],
            workers=workers, scheduler=scheduler,
            progress=progress, strips=strips,
        )  # fmt: skip
        return image

    def check_keywords(self, kw: dict) -> None:
        """Refuse what the sheet level does not model (a thickness, bending, a method).

        Parameters
        ----------
        kw : dict
            :func:`strainmodel.predict_image`'s keywords for the sweeps.
        """
        for name, unit in (("thickness", "mm"), ("pretension", "(strain)")):
            if kw.get(name) is None:
                continue
            v = check_finite(name, kw[name], unit)  # (a number: "abc" or nan is refused)
            if v < 0.0:
                raise ParameterError(f"{name}={fmt(v)} {unit} must be >= 0")
            if v > 0.0:
                raise ParameterError(
                    f"{name}={fmt(v)} is not the sheet level's: the sheet has no "
                    "thickness or bending yet (its tension is tension_ratio's)"
                )
        if str(kw.get("method") or "auto") != "auto":
            raise ParameterError(
                f"method={kw['method']!r}: the sheet level has its own (finite elements), not "
                "the strips' methods"
            )
        unknown = set(kw) - SHEET_KEYS
        if unknown:
            raise ParameterError(f"{sorted(unknown)[0]} is not a parameter of the sheet level")
