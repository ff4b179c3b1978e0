"""Placement: where the finger sits over the surface, and what yields where it cannot.

Kept apart from the numerical methods: a placement turns the scene and the finger's
positions into a lift H per position (the finger's height, mm) and, per surface
feature, how far that feature is pressed into its support ("sinks"). The membrane is
then solved over the surface as placed, by whatever method.

* :class:`Riding` (the SI's geometric model): the rigid finger rests on the surface,
  ``H = max_x [s(x) - g(x - u)]``, with an optional floor ``min_lift`` (the SI's
  "Nonlinear Amplification": a fixed offset limiting the penetration). Nothing
  yields, so a feature under the finger's margin lifts the whole finger.
* :class:`FixedHeight`: the rig holds the finger at ``height`` (a stepper-driven z
  axis). What would penetrate the finger's solid parts is taken up elsewhere: a share
  ``compliance`` (phi) by lifting the finger, ``H = H0 + phi * max(0, H_riding - H0)``
  (the mount, the z axis and the plate's support yield), the rest by the features
  themselves, each as a whole (a hollow braille dome, a dot on a compliant support):
  feature k keeps its shape and sinks by ``max(0, H_k - H)``, H_k being the riding
  lift it alone would give, until it just meets the finger. phi = 0 holds the
  height, phi = 1 is riding contact. The bare plate does not yield (H >= the lift on
  the plate alone). A feature's sinking strains nothing by itself, and nothing is
  clipped: clipping the surface to the finger (min(s, g + H0)) would raise a wall
  where a feature straddles a groove corner, and a spike of strain with it.

Features are a :class:`~strainmodel.Plate`'s features; a :class:`~strainmodel.Profile`
surface's are its runs above its lowest level (a sampled plate's dots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import ParameterError, check_coordinate, check_finite, fmt
from ._features import Plate
from ._profile import Profile

__all__ = [
    "FixedHeight",
    "Placed",
    "Placement",
    "Riding",
    "feature_lifts",
    "place",
    "profile_features",
    "sunk_profile",
]


class Placement:
    """How the finger is placed over the surface (see the module's docstring).

    Examples
    --------
    >>> import strainmodel as sm
    >>> [p.yields for p in (sm.Riding(), sm.FixedHeight(0.2))]  # a held finger sinks dots
    [False, True]
    """

    def combine(self, riding: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """The lift, mm, from the riding lift of the whole surface at each position.

        Parameters
        ----------
        riding : ndarray of shape (n,), mm
            The riding lift at each position.

        Returns
        -------
        ndarray of shape (n,), mm
            The finger's lift there.
        """
        raise NotImplementedError

    @property
    def yields(self) -> bool:
        """Whether features may sink (only a fixed height presses them)."""
        return False


@dataclass(frozen=True)
class Riding(Placement):
    """The rigid finger rests on the surface (the SI's geometric model).

    Parameters
    ----------
    min_lift : float, mm, optional
        A floor on its lift (the SI's fixed offset).

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> sm.Riding(0.1).combine(np.array([0.0, 0.3])).tolist()  # lifts it would ride at
    [0.1, 0.3]
    """

    min_lift: float | None = None

    def __post_init__(self) -> None:
        if self.min_lift is not None:
            object.__setattr__(self, "min_lift", check_coordinate("min_lift", self.min_lift))

    def combine(self, riding: np.ndarray) -> np.ndarray:
        """The riding lift itself, floored at ``min_lift`` where one is given.

        Parameters
        ----------
        riding : ndarray of shape (n,), mm
            The riding lift at each position.

        Returns
        -------
        ndarray of shape (n,), mm
            The finger's lift there.
        """
        return riding if self.min_lift is None else np.maximum(riding, self.min_lift)


@dataclass(frozen=True)
class FixedHeight(Placement):
    """The rig holds the finger at a height; what would penetrate it sinks the features.

    Parameters
    ----------
    height : float, mm
        The finger's lift above the plate.
    compliance : float, share 0..1
        phi: the share of what would penetrate the finger that lifts it (the rig's
        give); the rest sinks the features it meets, each as a whole. 1 is riding.

    Examples
    --------
    >>> import numpy as np, strainmodel as sm
    >>> sm.FixedHeight(0.2, compliance=0.5).combine(np.array([0.0, 0.6])).tolist()
    [0.2, 0.4]
    """

    height: float
    compliance: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check_coordinate("FixedHeight.height", self.height))
        if isinstance(self.compliance, bool):
            raise ParameterError(f"FixedHeight.compliance={self.compliance!r} must be a number")
        phi = check_finite("FixedHeight.compliance", self.compliance, "(share)")
        if not 0.0 <= phi <= 1.0:
            raise ParameterError(
                f"FixedHeight.compliance={fmt(phi)} (share) must lie in 0..1 "
                "(0: the rig holds its height, 1: riding contact)"
            )
        object.__setattr__(self, "compliance", phi)

    def combine(self, riding: np.ndarray) -> np.ndarray:
        """The height held, raised by ``compliance`` times what the riding lift exceeds it by.

        Parameters
        ----------
        riding : ndarray of shape (n,), mm
            The riding lift at each position.

        Returns
        -------
        ndarray of shape (n,), mm
            ``height + compliance * max(riding - height, 0)``.
        """
        h0 = self.height
        return h0 + self.compliance * np.maximum(riding - h0, 0.0)

    @property
    def yields(self) -> bool:
        """Whether features sink: unless ``compliance`` is 1 (riding)."""
        return self.compliance < 1.0


@dataclass(frozen=True)
class Placed:
    """A placement's answer for many positions.

    ``lift`` (n,) mm; ``sinks`` (features, n) mm, each feature's sinking (zero where it
    is out of reach), or None where nothing yields; ``base`` the lift on the bare plate.
    ``given``: the caller's (an image's, from the finger's whole 3-D footprint), which a
    level that places the finger again on its own finer curves must keep instead.
    """

    lift: np.ndarray
    sinks: np.ndarray | None = None
    base: float = 0.0
    given: bool = False

    @property
    def any_sink(self) -> bool:
        return self.sinks is not None and bool((self.sinks > 0.0).any())

    def at(self, i: int) -> Placed:
        """The placement at position ``i`` alone."""
        return self.subset(slice(i, i + 1))

    def subset(self, which) -> Placed:
        """The placement at the positions ``which`` (an index array or a slice)."""
        sinks = None if self.sinks is None else self.sinks[:, which]
        return Placed(self.lift[which], sinks, self.base, self.given)


def profile_features(surface: Profile) -> list[tuple[int, int]]:
    """A Profile's features: (first, last) vertex indices of each.

    Each run above its lowest level, with the base-level vertices that bound it.
    """
    z = surface.z
    zb = float(z.min())
    up = z > zb + 1e-12 * (1.0 + abs(zb))
    edges = np.diff(np.concatenate([[0], up.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return [
        (max(int(a) - 1, 0), min(int(b) + 1, z.size - 1)) for a, b in zip(starts, ends, strict=True)
    ]


def _feature_profile(surface: Profile, span: tuple[int, int]) -> Profile:
    """The surface with only one feature standing on its base level."""
    i, j = span
    zb = float(surface.z.min())
    z = np.full(surface.z.shape, zb)
    z[i : j + 1] = surface.z[i : j + 1]
    return Profile(surface.x, z, "feature")


def place(
    placement: Placement, finger: Profile, surface, shifts: np.ndarray, lift_fn, lifts=None
) -> Placed:
    """Lift and sinks for each shift.

    ``lift_fn(finger, surface, shifts)`` is the exact riding lift of the scene's kind
    of surface (a Plate's or a Profile's); or ``lifts``, each feature's riding lift
    (:func:`feature_lifts`, features x shifts, mm), found another way.
    """
    shifts = np.asarray(shifts, dtype=float)
    base = -float(finger.lower(finger.x).min())
    if isinstance(surface, Profile):
        base += float(surface.z.min())
    if not placement.yields and lifts is None:
        lift = np.maximum(placement.combine(lift_fn(finger, surface, shifts)), base)
        return Placed(lift, None, base)
    if lifts is None:
        lifts = feature_lifts(finger, surface, shifts, lift_fn)
    riding = np.maximum(lifts.max(axis=0, initial=-np.inf), base)
    lift = np.maximum(placement.combine(riding), base)
    if not placement.yields:
        return Placed(lift, None, base)
    sinks = np.where(np.isfinite(lifts), np.maximum(lifts - lift[None, :], 0.0), 0.0)
    return Placed(lift, sinks, base)


def feature_lifts(finger: Profile, surface, shifts: np.ndarray, lift_fn) -> np.ndarray:
    """The riding lift each feature of ``surface`` alone gives, (features, n) mm.

    -inf where the feature is out of the finger's reach.
    """
    if isinstance(surface, Plate):
        parts = [Plate([(f, xc)]) for f, xc in zip(surface.features, surface.centres, strict=True)]
        left, right = surface.extents if len(surface) else (np.zeros(0), np.zeros(0))
    else:
        spans = profile_features(surface)
        parts = [_feature_profile(surface, sp) for sp in spans]
        left = np.array([surface.x[a] for a, _ in spans])
        right = np.array([surface.x[b] for _, b in spans])
    fx0, fx1 = finger.span
    lifts = np.full((len(parts), shifts.size), -np.inf)
    for k, part in enumerate(parts):
        sel = np.flatnonzero((right[k] > fx0 + shifts) & (left[k] < fx1 + shifts))
        if sel.size:
            lifts[k, sel] = lift_fn(finger, part, shifts[sel])
    return lifts


def sunk_profile(surface: Profile, sinks: np.ndarray) -> Profile:
    """A Profile surface with each of its features sunk by ``sinks[k]`` mm.

    Its shape kept (see :func:`profile_features`), cut at the base level (crossings
    exact).
    """
    spans = profile_features(surface)
    x, z0 = surface.x, surface.z
    zb = float(z0.min())
    z = z0.copy()
    cut_at, cut_x = [], []
    for (i, j), d in zip(spans, sinks, strict=True):
        if d <= 0.0:
            continue
        seg = z0[i : j + 1] - d
        # Where a lowered edge crosses the base level, the crossing is a vertex.
        a, b = seg[:-1] - zb, seg[1:] - zb
        cross = np.flatnonzero((a > 0) != (b > 0))
        t = a[cross] / (a[cross] - b[cross])
        e = i + cross  # edge e runs from vertex e to e + 1
        cut_at.append(e + 1)
        cut_x.append(x[e] + t * (x[e + 1] - x[e]))
        z[i : j + 1] = np.maximum(seg, zb)
    if not cut_at:
        return Profile(x, z, surface.name)
    at = np.concatenate(cut_at)
    xx = np.insert(x, at, np.concatenate(cut_x))
    zz = np.insert(z, at, zb)
    return Profile(np.maximum.accumulate(xx), zz, surface.name)


def check_placement(placement, min_lift) -> Placement:
    """The scene's placement from the ``placement`` and ``min_lift`` arguments."""
    if placement is None:
        return Riding(min_lift)
    if not isinstance(placement, Placement):
        raise ParameterError(
            f"placement={placement!r} must be strainmodel.Riding(...) or FixedHeight(...)"
        )
    if min_lift is not None:
        shown = fmt(float(min_lift)) if isinstance(min_lift, int | float) else repr(min_lift)
        raise ParameterError(
            f"min_lift={shown} mm and placement are both given: give the floor as "
            "Riding(min_lift=...)"
        )
    return placement
