"""Braille plates in 3-D and the scan image a finger is predicted to record over one.

A plate is built from text with a grade-1 braille table (letters and digits) at
standard cell dimensions; its dots are spherical caps. A scan image is predicted
section by section (DESIGN.md): with the finger at (X, Y) each sensing strip sees
the plate's section across the groove at its own y, averaged over its width, and
3-D caps give analytic circular sections.
"""

from __future__ import annotations

import numpy as np

from ._errors import ParameterError, check_positive
from ._features import Plate, SphericalCap
from ._profile import Profile
from ._solver import sweep

__all__ = ["BRAILLE", "BraillePlate", "predict_image"]

# Grade-1 braille: dots 1-2-3 run down the left column, 4-5-6 down the right.
BRAILLE = {
    "a": (1,),
    "b": (1, 2),
    "c": (1, 4),
    "d": (1, 4, 5),
    "e": (1, 5),
    "f": (1, 2, 4),
    "g": (1, 2, 4, 5),
    "h": (1, 2, 5),
    "i": (2, 4),
    "j": (2, 4, 5),
    "k": (1, 3),
    "l": (1, 2, 3),
    "m": (1, 3, 4),
    "n": (1, 3, 4, 5),
    "o": (1, 3, 5),
    "p": (1, 2, 3, 4),
    "q": (1, 2, 3, 4, 5),
    "r": (1, 2, 3, 5),
    "s": (2, 3, 4),
    "t": (2, 3, 4, 5),
    "u": (1, 3, 6),
    "v": (1, 2, 3, 6),
    "w": (2, 4, 5, 6),
    "x": (1, 3, 4, 6),
    "y": (1, 3, 4, 5, 6),
    "z": (1, 3, 5, 6),
    " ": (),
}
NUMBER_SIGN = (3, 4, 5, 6)
DIGITS = dict(zip("1234567890", "abcdefghij", strict=True))
_DOT_XY = {1: (0, 0), 2: (0, 1), 3: (0, 2), 4: (1, 0), 5: (1, 1), 6: (1, 2)}


class BraillePlate:
    """A flat plate with braille text in spherical-cap dots (mm).

    Text runs along +x from ``origin`` (the first cell's dot 1); lines of text
    (``\\n``) go down in -y by ``line_pitch``. Letters are lower-cased; a run of digits
    takes one number sign. Defaults: the SI's dots (about 1.5 mm base, 0.7 mm tall),
    2.5 mm dot pitch, 6.2 mm cell pitch, 10 mm line pitch.
    """

    def __init__(
        self,
        text: str,
        origin=(0.0, 0.0),
        dot: SphericalCap | None = None,
        dot_pitch: float = 2.5,
        cell_pitch: float = 6.2,
        line_pitch: float = 10.0,
    ):
        self.dot = dot if dot is not None else SphericalCap(1.5, 0.7)
        if not isinstance(self.dot, SphericalCap):
            raise ParameterError(f"dot={dot!r} must be a SphericalCap")
        p = check_positive("dot_pitch", dot_pitch)
        c = check_positive("cell_pitch", cell_pitch)
        lp = check_positive("line_pitch", line_pitch)
        if p < self.dot.base_diameter:
            raise ParameterError(
                f"dot_pitch={p:g} mm must be >= the dot's base diameter "
                f"{self.dot.base_diameter:g} mm (dots would overlap)"
            )
        if c < p + self.dot.base_diameter:
            raise ParameterError(f"cell_pitch={c:g} mm is too small for dot_pitch={p:g} mm")
        self.text = text
        dots = []
        for row, line in enumerate(text.split("\n")):
            cells = []
            in_number = False
            for ch in line.lower():
                if ch in DIGITS:
                    if not in_number:
                        cells.append(NUMBER_SIGN)
                        in_number = True
                    cells.append(BRAILLE[DIGITS[ch]])
                    continue
                in_number = False
                if ch not in BRAILLE:
                    raise ParameterError(
                        f"text: {ch!r} has no grade-1 braille cell here (letters, digits, space)"
                    )
                cells.append(BRAILLE[ch])
            for k, cell in enumerate(cells):
                for d in cell:
                    i, j = _DOT_XY[d]
                    dots.append((origin[0] + k * c + i * p, origin[1] - row * lp - j * p))
        self.dots = np.array(dots, dtype=float).reshape(-1, 2)

    def __repr__(self) -> str:
        return f"BraillePlate({self.text!r}, {len(self.dots)} dots)"

    def section(self, y: float) -> Plate:
        """The plate's section at ``y`` (mm): one circular cap section per dot it cuts."""
        near = np.abs(self.dots[:, 1] - y) < self.dot.sphere_radius
        items = []
        for x, yd in self.dots[near]:
            s = self.dot.section(y - yd)
            if s is not None:
                items.append((s, float(x)))
        return Plate(items)


def predict_image(
    profiles,
    plate: BraillePlate,
    origin,
    pitch: float,
    nx: int,
    ny: int,
    strip_offsets,
    strip_width: float = 0.0,
    width_samples: int = 3,
    progress=None,
    **kw,
) -> np.ndarray:
    """The strain image each sensing strip records over ``plate``.

    Parameters
    ----------
    profiles : Profile or sequence of Profile
        The finger's section for each strip (one Profile serves all).
    plate : BraillePlate
    origin : (x, y) of the first scan position (the groove's centre), mm
    pitch : scan step in x and y, mm; ``nx`` x ``ny`` positions
    strip_offsets : y of each strip relative to the finger's centre, mm
    strip_width : mm; the strain is averaged over it (Gauss-Legendre,
        ``width_samples`` points)
    progress : optional callable(done, total), called once per scan row
    **kw : passed to :func:`sweep` (clamps, gauge, min_lift, method, tolerance)

    Returns
    -------
    ndarray of shape (n_strips, ny, nx): strain; row i is y = origin_y + i * pitch.
    """
    offsets = [float(v) for v in strip_offsets]
    if isinstance(profiles, Profile):
        profiles = [profiles] * len(offsets)
    profiles = list(profiles)
    if len(profiles) != len(offsets):
        raise ParameterError(f"{len(profiles)} profiles for {len(offsets)} strips")
    h = check_positive("pitch", pitch)
    if int(nx) != nx or int(ny) != ny or nx < 1 or ny < 1:
        raise ParameterError(f"nx={nx!r}, ny={ny!r} must be whole numbers >= 1")
    if strip_width < 0:
        raise ParameterError(f"strip_width={strip_width:g} mm must be >= 0")
    if strip_width > 0 and width_samples > 1:
        nodes, weights = np.polynomial.legendre.leggauss(int(width_samples))
        dys, ws = nodes * strip_width / 2, weights / 2
    else:
        dys, ws = np.zeros(1), np.ones(1)
    xs = origin[0] + h * np.arange(int(nx))
    image = np.zeros((len(offsets), int(ny), int(nx)))
    cache: dict = {}
    # Strips of a uniform finger have equal sections: solve each distinct one once.
    same: dict = {}
    profiles = [same.setdefault((q.x.tobytes(), q.z.tobytes()), q) for q in profiles]
    for iy in range(int(ny)):
        y = origin[1] + iy * h
        for k, (prof, off) in enumerate(zip(profiles, offsets, strict=True)):
            acc = np.zeros(int(nx))
            for dy, w in zip(dys, ws, strict=True):
                key = (id(prof), round(y + off + dy, 9))
                if key not in cache:
                    section = plate.section(key[1])
                    cache[key] = sweep(prof, section, xs, **kw).strain
                acc += w * cache[key]
            image[k, iy] = acc
        if progress is not None:
            progress(iy + 1, int(ny))
    return image
