"""The touch depth study: the target's response and its ghost against the touch depth.

The SI's S22b and S22d question: does a shallower touch lose the ghost? At each depth
the rig holds the finger at a fixed height, that far below first contact of the target
with the finger's lowest point (a proud insert's face, where it stands out), and the
target passes under the finger's section at y = 0. The primary is the strongest strain
while the target overlaps the sensing groove (the insert's own groove, where there is
an insert), the ghost the strongest while it does not (0: none): a response to a
feature the finger should not have seen there.
"""

from __future__ import annotations

import reprlib
from dataclasses import dataclass

import numpy as np

import strainmodel as sm

from ._cad import Finger, cached_build
from ._design import MAX_DEPTH, Design
from ._errors import DesignError
from ._section import section, solver_kwargs

__all__ = ["DepthStudy", "depth_study", "placement_for"]

MAX_DEPTHS = 100  #: depths one study takes


@dataclass(frozen=True)
class DepthStudy:
    """Primary and ghost against the touch depth (mm; strains dimensionless).

    The primary is the strongest strain while the target overlaps the sensing groove, the
    ghost the strongest while it does not (:func:`depth_study`).

    Parameters
    ----------
    design : Design
    depths : ndarray, mm
        The rig's touch depths below first contact.
    primary : ndarray
        The strongest strain with the target over the sensing groove, per depth.
    primary_at : ndarray, mm
        Where the target is then (x under the finger).
    ghost : ndarray
        The strongest strain with the target beside it (0: none).
    ghost_at : ndarray, mm
        Where the target is then (NaN where there is none).
    lowest : float, mm
        The finger's lowest point the depths count from (0: its bottom; < 0: a proud
        insert's face).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> s = fd.depth_study(fd.load_design(fd.example("insert16.toml")), [0.5, 0.3])
    >>> [round(float(v), 3) for v in s.primary], [round(float(v), 4) for v in s.ghost]
    ([0.103, 0.028], [0.0343, 0.0343])
    """

    design: Design
    depths: np.ndarray  #: the rig's touch depths below first contact, mm
    primary: np.ndarray  #: the strongest strain, the target over the sensing groove
    primary_at: np.ndarray  #: where the target is then (x under the finger), mm
    ghost: np.ndarray  #: the strongest strain with the target beside it (0: none)
    ghost_at: np.ndarray  #: where the target is then, mm (NaN where there is none)
    #: the finger's lowest point the depths count from, mm (0: its bottom; < 0: a proud
    #: insert's face, which a touch meets first)
    lowest: float = 0.0

    @property
    def ratio(self) -> np.ndarray:
        """Ghost over primary at each depth (NaN where nothing is strained)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.primary > 0, self.ghost / self.primary, np.nan)

    def rows(self) -> list[dict]:
        """One plain record per depth (for tables and JSON).

        Returns
        -------
        list of dict
            ``depth_mm``, ``primary_strain``, ``primary_at_mm``, ``ghost_strain``,
            ``ghost_at_mm`` and ``ghost_over_primary`` (None where there is no such strain).
        """
        out = []
        for k, d in enumerate(self.depths):
            ghost = float(self.ghost[k])
            out.append(
                {
                    "depth_mm": float(d),
                    "primary_strain": float(self.primary[k]),
                    "primary_at_mm": float(self.primary_at[k]) if self.primary[k] > 0 else None,
                    "ghost_strain": ghost,
                    "ghost_at_mm": float(self.ghost_at[k]) if ghost > 0 else None,
                    "ghost_over_primary": float(self.ratio[k]) if self.primary[k] > 0 else None,
                }
            )
        return out


def placement_for(
    design: Design, depth: float | None = None, lowest: float = 0.0
) -> sm.FixedHeight:
    """Where the rig holds the finger for a touch ``depth`` mm below first contact.

    By default the scan's touch depth. First contact is the membrane meeting a dot's top
    (the finger's lowest point a dot height plus the membrane's thickness above the
    plate), the lowest point at ``lowest`` mm in the finger's coordinates (its bottom,
    0, by default; a proud insert's face stands below it); ``scan.compliance`` is the
    share the finger is lifted by what it would press into.
    """
    scan, m = design.scan, design.membrane
    d = scan.touch_depth if depth is None else float(depth)
    h = design.target.height
    return sm.FixedHeight(h + m.thickness - d - lowest, compliance=scan.compliance)


def depths_of(design: Design, depths=None) -> np.ndarray:
    """The depths to study: ``depths`` checked, or five across ``target.depths``."""
    if depths is None:
        lo, hi = design.target.depths
        return np.unique(np.linspace(lo, hi, 5))  # (one, where the range is one depth)
    if not isinstance(depths, list | tuple | np.ndarray):
        raise DesignError(f"depths={reprlib.repr(depths)} must be a list of touch depths in mm")
    if not 1 <= len(depths) <= MAX_DEPTHS:
        raise DesignError(f"depths: {len(depths)} given; give 1 to {MAX_DEPTHS} touch depths in mm")
    out = []
    for k, d in enumerate(depths):
        if isinstance(d, bool) or not isinstance(d, int | float | np.integer | np.floating):
            raise DesignError(f"depths[{k}]={reprlib.repr(d)} must be a number in mm")
        v = float(d)
        if not (np.isfinite(v) and 0.0 < v <= MAX_DEPTH):
            raise DesignError(
                f"depths[{k}]={v:g} mm must be a finite touch depth in 0..{MAX_DEPTH:g} mm"
            )
        out.append(v)
    return np.array(out)


def depth_study(
    design: Design,
    depths=None,
    finger: Finger | None = None,
    positions=None,
    profile: sm.Profile | None = None,
) -> DepthStudy:
    """The target's primary and ghost at each touch depth (mm below first contact).

    See the module's docstring for what each is.

    ``depths``: default five across ``target.depths``; ``positions``: the target's x under
    the finger, mm (default: across the finger and a millimetre beyond, 1601 of them);
    ``profile``: the finger's section at y = 0 where the caller has it already.

    Parameters
    ----------
    design : Design
        With a groove.
    depths : sequence of float, optional, mm
        1 to 100 of them, each in 0..10 mm.
    finger : Finger, optional
        Default: the design's (:func:`cached_build`).
    positions : sequence of float, optional, mm
        Rising, 3 to 100 000 of them.
    profile : strainmodel.Profile, optional

    Returns
    -------
    DepthStudy

    Examples
    --------
    >>> import fingerdesign as fd
    >>> s = fd.depth_study(fd.load_design(fd.example("groove5.toml")), [0.5])
    >>> round(float(s.primary[0]), 4), float(s.ghost[0])  # a wide groove: no ghost beside it
    (0.0488, 0.0)
    """
    if design.groove is None:
        raise DesignError(
            f"{design.name}: the depth study needs a [groove] (its ghost is the response "
            "with the target beside the groove that senses it)"
        )
    ds = depths_of(design, depths)
    finger = finger if finger is not None else cached_build(design)
    prof = profile if profile is not None else section(finger, 0.0, tolerance=1e-4)
    kw = solver_kwargs(finger, prof)
    half = design.finger.width / 2
    x = np.linspace(-half - 1.0, half + 1.0, 1601) if positions is None else _positions(positions)
    dot = design.target.feature()
    inside = np.abs(x) <= sensing_half(design) + design.target.width / 2
    # depths below first contact with the finger's lowest point: a proud insert's face
    # meets the target before the finger's bottom does
    low = min(float(prof.z.min()), 0.0)
    rows = []
    for d in ds:
        at = placement_for(design, d, lowest=low)
        s = sm.position_response(prof, dot, x, placement=at, **kw).strain
        p = int(np.argmax(np.where(inside, s, -np.inf))) if inside.any() else None
        q = int(np.argmax(np.where(inside, -np.inf, s))) if (~inside).any() else None
        primary = (float(s[p]), float(x[p])) if p is not None and s[p] > 0 else (0.0, np.nan)
        ghost = (float(s[q]), float(x[q])) if q is not None and s[q] > 0 else (0.0, np.nan)
        rows.append((*primary, *ghost))
    p, pa, gh, ga = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    return DepthStudy(design, ds, p, pa, gh, ga, low)


MAX_POSITIONS = 100_000  #: the target's positions one study takes


def _positions(positions) -> np.ndarray:
    """``positions`` as finite real mm, rising, 3 to :data:`MAX_POSITIONS` of them."""
    try:
        x = np.asarray(positions)
    except (TypeError, ValueError) as err:
        raise DesignError(f"positions={reprlib.repr(positions)} must be numbers in mm") from err
    if x.dtype.kind not in "iuf" or x.ndim != 1 or not 3 <= x.size <= MAX_POSITIONS:
        raise DesignError(
            f"positions={reprlib.repr(positions)} must be 3 to {MAX_POSITIONS} real numbers in "
            "mm, in a row"
        )
    x = x.astype(float)
    if not (np.isfinite(x).all() and (np.diff(x) > 0).all()):
        raise DesignError("positions: every one must be a finite number in mm, each above the last")
    return x


def sensing_half(design: Design) -> float:
    """Half the width of the groove that senses, mm: the insert's own, else the groove's."""
    if design.insert is not None:
        return design.insert.groove_width / 2
    return design.groove.width / 2
