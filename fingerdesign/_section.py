"""Cross-sections of a built finger as strainmodel profiles (the membrane side).

``section`` cuts every part the membrane lies on (body and insert) with the plane
y = const, checks OCCT's answer against the design's exact section area and face
count, samples each face's outline with ``Wire.positions(deflection=...)`` (which
keeps every corner and follows the wire's own orientation), and returns the lower
envelope of all parts together as a ``strainmodel.Profile`` in (x, z). A finger from
``cached_build`` has its sections read from the section cache (:mod:`._cache`) where
they were cut before.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np

import strainmodel as sm

from . import _cache
from ._cad import Finger, expected_section_area
from ._design import BumpKind, Design
from ._errors import DesignError, SectionError

__all__ = [
    "analytic_section",
    "footprint",
    "lower_envelope",
    "section",
    "sections",
    "solver_kwargs",
]

_AREA_RTOL = 1e-6


def _check_tolerance(tolerance) -> float:
    try:
        t = float(tolerance)
    except (TypeError, ValueError) as err:
        raise DesignError(f"tolerance={tolerance!r} must be a number in mm") from err
    if not (t > 0 and np.isfinite(t)):
        raise DesignError(f"tolerance={t:g} mm must be finite and > 0")
    return t


def _faces(bd, part, y: float, name: str):
    plane = bd.Plane(origin=(0, y, 0), x_dir=(1, 0, 0), z_dir=(0, -1, 0))
    try:
        cut = bd.section(part, plane)
    except Exception as err:  # OCCT raises assorted types
        raise SectionError(f"section of {name} at y={y:g} mm failed in OCCT: {err}") from err
    faces = cut.faces() if cut is not None else []
    return plane, list(faces)


def _outline(bd, plane, face, tolerance: float) -> np.ndarray:
    local = plane.to_local_coords(face)
    pts = local.outer_wire().positions(deflection=tolerance)
    xy = np.array([(p.X, p.Y) for p in pts], dtype=float)
    if np.allclose(xy[0], xy[-1]):
        xy = xy[:-1]
    return xy


def _lower_chain(poly: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The part of a closed polygon seen from below, left to right."""
    x, z = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)
    if area < 0:  # make it counter-clockwise: then the lower chain runs left to right
        poly = poly[::-1]
        x, z = poly[:, 0], poly[:, 1]
    n = x.size
    i0 = int(np.lexsort((z, x))[0])  # leftmost, lowest
    i1 = int(np.lexsort((z, -x))[0])  # rightmost, lowest
    idx = (i0 + np.arange(((i1 - i0) % n) + 1)) % n
    cx, cz = x[idx], z[idx]
    dx = np.diff(cx)
    slack = 1e-9 * max(1.0, float(np.ptp(x)))
    if (dx < -slack).any():  # an overhang (an undercut): what is seen from below
        return _seen_from_below(poly, slack, where)
    return np.maximum.accumulate(cx), cz


def _seen_from_below(poly: np.ndarray, slack: float, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The lower envelope of a closed polygon whose bottom folds back.

    Over each x the lowest of its edges, walls where that jumps. The edges of a simple
    polygon cross only at their ends, so the envelope breaks only at vertices
    (lower_envelope checks that between them).
    """
    a, b = poly, np.roll(poly, -1, axis=0)
    keep = np.abs(b[:, 0] - a[:, 0]) > slack  # a vertical edge is a wall: the jumps give it
    lo = np.where((a[:, 0] <= b[:, 0])[:, None], a, b)[keep]
    hi = np.where((a[:, 0] <= b[:, 0])[:, None], b, a)[keep]
    edges = [(np.array([p[0], q[0]]), np.array([p[1], q[1]])) for p, q in zip(lo, hi, strict=True)]
    try:
        return lower_envelope(edges)
    except SectionError as err:
        raise SectionError(f"{where}: {err}") from err


def _limits(cx, cz, X):
    """Left and right limits of a chain (a polyline with walls) at X; inf off its span."""
    n = cx.size
    lo = np.searchsorted(cx, X, side="left")
    hi = np.searchsorted(cx, X, side="right")

    def lerp(i0, i1):
        i0 = np.clip(i0, 0, n - 1)
        i1 = np.clip(i1, 0, n - 1)
        d = cx[i1] - cx[i0]
        t = np.where(d > 0, (X - cx[i0]) / np.where(d > 0, d, 1.0), 1.0)
        return cz[i0] + t * (cz[i1] - cz[i0])

    left = np.where((X > cx[0]) & (X <= cx[-1]), lerp(lo - 1, lo), np.inf)
    right = np.where((X >= cx[0]) & (X < cx[-1]), lerp(hi - 1, hi), np.inf)
    # At the span's ends the chain's own end points count from the inside.
    left = np.where(X == cx[-1], np.minimum(left, cz[-1]), left)
    right = np.where(X == cx[0], np.minimum(right, cz[0]), right)
    return left, right


def lower_envelope(chains) -> tuple[np.ndarray, np.ndarray]:
    """The lower envelope of several lower chains, as a polyline with walls."""
    X = np.unique(np.concatenate([c[0] for c in chains]))
    L = np.full(X.size, np.inf)
    R = np.full(X.size, np.inf)
    for cx, cz in chains:
        lft, rgt = _limits(cx, cz, X)
        L = np.minimum(L, lft)
        R = np.minimum(R, rgt)
    xs, zs = [], []
    for x, a, b in zip(X, L, R, strict=True):
        for v in (a, b):
            if np.isfinite(v) and not (zs and xs[-1] == x and zs[-1] == v):
                xs.append(float(x))
                zs.append(float(v))
    ex, ez = np.array(xs), np.array(zs)
    # Chains of separate parts must not cross between breakpoints (they would need a
    # vertex there); check at the midpoints rather than assume it.
    mid = (X[1:] + X[:-1]) / 2
    best = np.full(mid.size, np.inf)
    for cx, cz in chains:
        inside = (mid > cx[0]) & (mid < cx[-1])
        best = np.where(inside, np.minimum(best, np.interp(mid, cx, cz)), best)
    env = np.interp(mid, ex, ez)
    ok = np.isfinite(best)
    if (np.abs(env[ok] - best[ok]) > 1e-9).any():
        raise SectionError("parts' bottoms cross between vertices; cannot merge them")
    return ex, ez


def section(finger, y: float = 0.0, tolerance: float = 1e-4, side: str = "bottom") -> sm.Profile:
    """The membrane side of the finger in the plane y (mm), as a strainmodel Profile.

    ``finger`` is a built finger (:func:`build`), or any build123d solid (a ``Part``,
    ``Solid`` or ``Compound``) or a list of them (parts the membrane lies on together,
    like a body and its insert), in their own coordinates, mm. Curves are sampled to
    the chord ``tolerance`` (mm) with every corner kept; parts are cut separately and
    merged (their lower envelope), so gaps and recesses are real geometry. ``side``:
    where the membrane lies, ``"bottom"`` (seen from below, as strainmodel's fingers
    are) or ``"top"`` (a finger pointing up: the profile is its top seen from above,
    with z negated so that it too is a ceiling). The clamps and gauge then default to
    the profile's ends (:func:`solver_kwargs` gives a built finger's own).

    A built finger's section is checked against the design's exact area and face
    count; any solid's against its faces' areas. Raises SectionError if OCCT's
    section is missing or partial.

    Parameters
    ----------
    finger : Finger, build123d shape, or sequence of build123d shapes
    y : float, mm
        The plane; on a built finger, |y| < half its length.
    tolerance : float, mm
        The chord error of sampled curves.
    side : {"bottom", "top"}
        Where the membrane lies (a built finger: its bottom).

    Returns
    -------
    strainmodel.Profile
        (x, z), mm.

    Examples
    --------
    >>> import build123d as bd, fingerdesign as fd
    >>> part = bd.Box(12, 10, 4) - bd.Pos(0, 0, -2) * bd.Box(3, 10, 2)  # a 3 x 1 mm groove
    >>> prof = fd.section(part, y=0.0)
    >>> [float(v) for v in (prof.x.min(), prof.x.max(), prof.z.min(), prof.z.max())]
    [-6.0, 6.0, -2.0, -1.0]
    """
    tol = _check_tolerance(tolerance)
    try:
        yv = float(y)
    except (TypeError, ValueError) as err:
        raise DesignError(f"y={y!r} must be a number in mm") from err
    if not np.isfinite(yv):
        raise DesignError(f"y={yv!r} mm must be finite")
    if side not in ("bottom", "top"):
        raise DesignError(f"side={side!r} must be 'bottom' or 'top' (where the membrane lies)")
    if not isinstance(finger, Finger):
        return _solid_section(finger, yv, tol, side)
    if side != "bottom":
        raise DesignError(f"side={side!r}: a built finger's membrane side is its bottom")
    half = finger.design.finger.length / 2
    if not (abs(yv) < half):
        raise DesignError(f"y={yv:g} mm must lie on the finger, |y| < {half:g} mm")
    entry = _cache.key(finger.design, "section", y=yv, tolerance=tol) if finger.cached else None
    kept = _cache.load(entry)
    if _cache.profile_arrays(kept):
        return sm.Profile(kept["x"], kept["z"], "finger")
    prof = _cut(finger, yv, tol)
    _cache.store(entry, x=prof.x, z=prof.z)
    return prof


def _cut(finger: Finger, yv: float, tol: float) -> sm.Profile:
    """A built finger's section at ``yv`` cut from its solids by OCCT, and checked."""
    import build123d as bd

    chains = []
    for name in finger.membrane_parts:
        plane, faces = _faces(bd, finger.solids[name], yv, name)
        want = expected_section_area(finger.design, name, yv)
        got = sum(f.area for f in faces)
        n_want = _face_count(finger.design, name)
        where = f"section of {name} at y={yv:g} mm"
        if not faces:
            raise SectionError(f"{where}: OCCT returned no face")
        if len(faces) != n_want or abs(got - want) > _area_slack(finger.design, name, want):
            raise SectionError(
                f"{where}: OCCT returned {len(faces)} face(s) of {got:.6g} mm^2, expected "
                f"{n_want} of {want:.6g} mm^2 (a partial section)"
            )
        # what OCCT's approximations (an oval's B-spline) allow its areas, too
        allow = _area_slack(finger.design, name, want) - _AREA_RTOL * want
        chains += [_chain(bd, plane, face, tol, where, allow=allow) for face in faces]
    x, z = lower_envelope(chains)
    return sm.Profile(x, z, "finger")


def _chain(bd, plane, face, tol: float, where: str, flip: bool = False, allow: float = 0.0):
    """One section face's lower chain.

    Its sampled outline checked against its area (to the sampling's tolerance, and ``allow``
    mm² more where OCCT approximates).
    """
    poly = _outline(bd, plane, face, tol)
    if flip:
        poly[:, 1] = -poly[:, 1]
    pa = 0.5 * abs(
        np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    )
    perim = np.hypot(*np.diff(np.vstack([poly, poly[:1]]), axis=0).T).sum()
    if abs(pa - face.area) > tol * perim + 1e-9 * face.area + allow:
        raise SectionError(
            f"{where}: the sampled outline's area {pa:.6g} mm^2 is off the face's "
            f"{face.area:.6g} mm^2 by more than the tolerance allows"
        )
    return _lower_chain(poly, where)


def _shapes(obj) -> list:
    """build123d shapes from a shape or an iterable of them (else DesignError)."""
    import build123d as bd

    items = [obj] if isinstance(obj, bd.Shape) else None
    if items is None and not isinstance(obj, (str, bytes, dict)):
        try:
            items = list(obj)
        except TypeError:
            items = None
    if not items or not all(isinstance(o, bd.Shape) for o in items):
        raise DesignError(
            f"finger={obj!r} must be a built finger (fd.build(design)) or build123d "
            "solids (a Part, Solid or Compound, or a list of them)"
        )
    for i, o in enumerate(items):
        if not o.solids() or not float(o.volume) > 0:
            raise DesignError(f"finger: shape {i} ({type(o).__name__}) has no solid volume")
    return items


def _solid_section(obj, y: float, tol: float, side: str) -> sm.Profile:
    import build123d as bd

    shapes = _shapes(obj)
    chains = []
    for i, shp in enumerate(shapes):
        bb = shp.bounding_box()
        if not (bb.min.Y < y < bb.max.Y):
            continue
        name = f"shape {i}" if len(shapes) > 1 else "the solid"
        plane, faces = _faces(bd, shp, y, name)
        where = f"section of {name} at y={y:g} mm"
        chains += [_chain(bd, plane, f, tol, where, flip=side == "top") for f in faces]
    if not chains:
        lo = min(s.bounding_box().min.Y for s in shapes)
        hi = max(s.bounding_box().max.Y for s in shapes)
        raise DesignError(f"y={y:g} mm must cut the solid, which spans {lo:g} < y < {hi:g} mm")
    x, z = lower_envelope(chains)
    return sm.Profile(x, z, "finger")


def _area_slack(design: Design, part: str, area: float) -> float:
    """How far OCCT's section area may be from the exact one, mm^2.

    A bump whose B-rep OCCT approximates (an oval's scaled sphere) says by how much
    (its shape's ``area_slack``).
    """
    slack = _AREA_RTOL * area
    if part == "body":
        slack += sum(b.form.area_slack(b) for b in design.bumps)
    return slack


def _face_count(design: Design, part: str) -> int:
    if part == "insert":
        full = design.insert_groove_depth >= design.groove.depth - design.insert.recess
        return 2 if full else 1
    return 1


def sections(finger, ys=None, tolerance: float = 1e-4, side: str = "bottom") -> list[sm.Profile]:
    """Sections at several y (mm).

    Default: a built finger's one per sensing strip, at its centre; any other solid's one at
    the middle of its extent in y.

    Parameters
    ----------
    finger : Finger, build123d shape, or sequence of build123d shapes
        As :func:`section`.
    ys : sequence of float, optional, mm
    tolerance : float, mm
    side : {"bottom", "top"}
        As :func:`section`.

    Returns
    -------
    list of strainmodel.Profile
        One per y.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> finger = fd.build(fd.Design(groove=fd.Groove("rect", 5.0, 2.0)))
    >>> [p.span for p in fd.sections(finger)]  # one per strip, at y = -2, 0, 2 mm
    [(-7.0, 7.0), (-7.0, 7.0), (-7.0, 7.0)]
    """
    if ys is None:
        if isinstance(finger, Finger):
            ys = finger.design.membrane.strip_offsets
        else:
            shapes = _shapes(finger)
            lo = min(s.bounding_box().min.Y for s in shapes)
            hi = max(s.bounding_box().max.Y for s in shapes)
            ys = [(lo + hi) / 2]
    return [section(finger, y, tolerance, side) for y in ys]


def footprint(finger: Finger, tolerance: float = 1e-4) -> sm.Footprint:
    """The finger's bottom in 3-D for its lift (:class:`strainmodel.Footprint`).

    A finger whose bottom does not change along y (a groove, an insert) is its section
    at y = 0 over its whole length. Bumps and divots change it: over each one's span in
    y the footprint is cut into bands, each with the section at its y nearest the
    bump's centre (a bump's most protruding there; a divot's farthest: the section
    that stands lowest), so the lift is never underestimated; elsewhere the plain
    body's section.

    Parameters
    ----------
    finger : Finger
        A built finger.
    tolerance : float, mm
        The sections' chord error (:func:`section`).

    Returns
    -------
    strainmodel.Footprint

    Examples
    --------
    >>> import fingerdesign as fd
    >>> finger = fd.build(fd.Design(groove=fd.Groove("rect", 5.0, 2.0)))
    >>> [(y0, y1) for y0, y1, _ in fd.footprint(finger).bands]  # one section, its length
    [(-10.0, 10.0)]
    """
    d = finger.design
    half = d.finger.length / 2
    if not d.bumps:
        return sm.Footprint.uniform(section(finger, 0.0, tolerance), d.finger.length)
    spans = [(b.y - b.diameter_y / 2, b.y + b.diameter_y / 2, b) for b in d.bumps]
    cuts = {-half, half}
    for y0, y1, _ in spans:
        cuts.update(np.linspace(max(y0, -half), min(y1, half), 10).tolist())
    cuts = sorted(cuts)
    bands = []
    plain = None
    for y0, y1 in pairwise(cuts):
        if y1 - y0 < 1e-9:
            continue
        over = [b for a0, a1, b in spans if a0 < y1 and a1 > y0]
        if not over:
            if plain is None:
                plain = section(finger, _plain_y(d, spans), tolerance)
            bands.append((y0, y1, plain))
            continue
        b = over[0]
        if b.kind is BumpKind.BUMP:
            y = min(max(b.y, y0), y1)
        else:
            y = y0 if abs(y0 - b.y) > abs(y1 - b.y) else y1
        y = min(max(y, -half + 1e-6), half - 1e-6)
        bands.append((y0, y1, section(finger, y, tolerance)))
    return sm.Footprint(tuple(bands))


def _plain_y(design: Design, spans) -> float:
    """A y where the finger's bottom has no bump or divot."""
    half = design.finger.length / 2
    for y in np.linspace(0.0, half * 0.99, 200):
        for yy in (y, -y):
            if all(not (a0 - 1e-6 <= yy <= a1 + 1e-6) for a0, a1, _ in spans):
                return float(yy)
    raise DesignError("the finger's bumps cover its whole length")  # pragma: no cover


def solver_kwargs(finger: Finger | Design, profile: sm.Profile | None = None) -> dict:
    """``clamps``, ``gauge`` and the membrane's model, for ``sm.solve`` / ``sm.sweep``.

    The clamps are the section's ends (the membrane is held on the finger's sides).
    The gauge is ``membrane.gauge_length`` if the design sets it, else the width of
    the groove the membrane spans (an insert's own, else the groove's: the SI's
    convention), else the clamp distance. ``thickness`` and ``pretension`` are the
    membrane's (they choose the model's level: taut, thick or elastic); ``level`` and
    ``tolerance`` the design's ``[model]``, where it sets them.

    Parameters
    ----------
    finger : Finger or Design
    profile : strainmodel.Profile, optional
        The section; without it the clamps are the finger's sides, +/- width / 2.

    Returns
    -------
    dict
        ``clamps`` (mm), ``gauge`` (mm), and ``thickness`` (mm), ``pretension``,
        ``level`` and ``tolerance`` where they apply.

    Examples
    --------
    >>> import fingerdesign as fd, strainmodel as sm
    >>> finger = fd.build(fd.Design(groove=fd.Groove("rect", 5.0, 2.0)))
    >>> profile = fd.section(finger, 0.0)
    >>> kw = fd.solver_kwargs(finger, profile)
    >>> kw
    {'clamps': (-7.0, 7.0), 'gauge': 5.0}
    >>> dot = sm.Plate([(sm.SphericalCap(1.5, 0.7), -1.5)])  # 1 mm inside the groove
    >>> round(sm.solve(profile, dot, **kw).strain, 4)
    0.0645
    """
    design = finger.design if isinstance(finger, Finger) else finger
    w = design.finger.width / 2
    x0, x1 = profile.span if profile is not None else (-w, w)
    m, g = design.membrane, design.groove
    if m.gauge_length is not None:
        gauge = m.gauge_length
    elif design.insert is not None:  # the membrane spans the insert's own groove
        gauge = design.insert.groove_width
    elif g is not None:
        gauge = g.width
    else:
        gauge = x1 - x0
    kw = {"clamps": (x0, x1), "gauge": gauge}
    if m.thickness > 0:
        kw["thickness"] = m.thickness
        if m.pretension > 0:
            kw["pretension"] = m.pretension
    model = design.model  # ([model]: as strainmodel's own defaults unless given)
    if model.level != "auto":
        kw["level"] = model.level
    if model.tolerance != 1e-6:
        kw["tolerance"] = model.tolerance
    return kw


def analytic_section(design: Design, y: float = 0.0, n: int = 401) -> sm.Profile:
    """The design's section at ``y`` from its parameters alone, without CAD (mm).

    The lower envelope the membrane meets: the rounded bottom edges, the groove (its
    shape's exact membrane side) or the insert in it (its recess, its own groove and
    the clearance gaps beside it, down to the groove's ceiling), and the round bumps or
    divots the plane cuts; curves sampled at ``n`` points each. The design search
    evaluates candidates on it; :func:`section` of the built finger agrees with it to
    the sampling (tested).

    Parameters
    ----------
    design : Design
    y : float, mm
    n : int
        Points per curve.

    Returns
    -------
    strainmodel.Profile
        (x, z), mm.

    Examples
    --------
    >>> import numpy as np, fingerdesign as fd
    >>> d = fd.Design(groove=fd.Groove("v", 3.0, 1.5))
    >>> exact = fd.analytic_section(d)
    >>> built = fd.section(fd.build(d), 0.0)
    >>> x = np.linspace(-6, 6, 241)
    >>> bool(np.abs(exact.lower(x) - built.lower(x)).max() < 1e-3)
    True
    """
    f, g, ins = design.finger, design.groove, design.insert
    w, r = f.width / 2, f.edge_radius
    pieces = []  # (x, z) runs, each starting and ending on z = 0, in x order
    if ins is not None:
        W, D, c, rc = g.width / 2, g.depth, ins.clearance, ins.recess
        gw, gd = ins.groove_width / 2, design.insert_groove_depth
        # its face (flat, tilted, measured or crowned) beside its own groove, each side
        left, fl = ins.face_between(-W + c, -gw, n)
        right, fr = ins.face_between(gw, W - c, n)
        px = [-W, -W, -W + c, *left, -gw, gw, *right, W - c, W, W]
        pz = [0.0, D, D, *fl, rc + gd, rc + gd, *fr, D, D, 0.0]
        pieces.append((np.array(px), np.array(pz)))
    elif g is not None:
        pieces.append(g.kind.membrane_side(g, n))
    for b in design.bumps:
        cut = b.form.profile(b, y, n)
        if cut is not None:
            bx, depth = cut
            pieces.append((bx, -depth if b.kind is BumpKind.BUMP else depth))
    pieces.sort(key=lambda p: p[0][0])
    t = np.linspace(np.pi, 1.5 * np.pi, max(n // 8, 9))
    xs = [-w + r + r * np.cos(t)] if r > 0 else [np.array([-w])]
    zs = [r + r * np.sin(t)] if r > 0 else [np.array([0.0])]
    for px, pz in pieces:
        xs.append(np.asarray(px, dtype=float))
        zs.append(np.asarray(pz, dtype=float))
    t = np.linspace(1.5 * np.pi, 2 * np.pi, max(n // 8, 9))
    xs.append(w - r + r * np.cos(t) if r > 0 else np.array([w]))
    zs.append(r + r * np.sin(t) if r > 0 else np.array([0.0]))
    x, z = np.concatenate(xs), np.concatenate(zs)
    keep = np.r_[True, (np.diff(x) != 0) | (np.diff(z) != 0)]  # joins repeat a point
    return sm.Profile(x[keep], z[keep], "finger")
