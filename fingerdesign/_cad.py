"""Designs as real build123d solids: body, groove, insert, bumps, holes, clamp plates.

build123d (and OCCT) load in about two seconds, so they are imported here, inside
the functions, and only by commands that build.
"""

from __future__ import annotations

import math
import threading
import time

from ._design import BumpKind, Design
from ._errors import DesignError

__all__ = ["Finger", "build", "cached_build"]

_BUILDING = threading.Lock()  #: held while a cached finger builds its solids


class Finger:
    """A built finger: its design and its parts (build123d ``Part``s by name).

    ``solids`` holds "body", "insert" (when the design has one), "clamp_left" and
    "clamp_right", all in the design's coordinates (mm): the bottom face at z = 0,
    the groove along y centred on x = 0. A finger from :func:`cached_build` builds them
    the first time they are asked for; its sections come from the section cache.

    Parameters
    ----------
    design : Design
    solids : dict of str to build123d Part, optional
        The parts, built; None: built when first asked for.
    build_seconds : float, s
        How long building them took.
    cached : bool
        Its sections and view meshes go through the section cache (then ``solids`` must
        be None).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> finger = fd.build(fd.Design(groove=fd.Groove("rect", 5.0, 2.0)))
    >>> finger
    Finger('finger', parts=['body', 'clamp_left', 'clamp_right'])
    >>> finger.membrane_parts, finger.print_turns["body"]  # printed upside down
    (('body',), (180.0, 0.0, 0.0))
    """

    __slots__ = ("_cached", "_design", "_seconds", "_solids")

    def __init__(
        self, design: Design, solids: dict | None = None, build_seconds: float = 0.0,
        cached: bool = False,
    ) -> None:  # fmt: skip
        if cached and solids is not None:  # its sections are its design's: its solids too
            raise ValueError("a cached finger builds its own solids: give cached or solids")
        self._design, self._solids, self._seconds = design, solids, float(build_seconds)
        self._cached = bool(cached)

    @property
    def design(self) -> Design:
        """The design it is built from."""
        return self._design

    @property
    def solids(self) -> dict:
        """The parts' solids by name (built now if they are not yet)."""
        if self._solids is None:
            with _BUILDING:  # (one build, whichever thread asks first)
                if self._solids is None:
                    built = build(self._design)
                    self._solids, self._seconds = built.solids, built.build_seconds
        return self._solids

    @property
    def built(self) -> bool:
        """Whether its solids exist (a cached finger's are built only when asked for)."""
        return self._solids is not None

    @property
    def build_seconds(self) -> float:
        """How long building its solids took, s (0 before they are built)."""
        return self._seconds

    @property
    def cached(self) -> bool:
        """Whether its sections and view meshes go through the section cache."""
        return self._cached

    @property
    def parts(self) -> tuple[str, ...]:
        """Its parts' names: its solids', or, before they are built, its design's."""
        if self._solids is not None:
            return tuple(self._solids)
        return ("body",) + (("insert",) if self._design.insert is not None else ()) + (
            "clamp_left", "clamp_right",
        )  # fmt: skip

    def __repr__(self) -> str:
        return f"Finger({self._design.name!r}, parts={list(self.parts)})"

    @property
    def print_turns(self) -> dict[str, tuple[float, float, float]]:
        """How each part is turned to print (degrees about x, y, z).

        The body and the insert upside down, on their flat tops (the groove then opens
        upwards and needs no support), a clamp plate on its broad face.
        """
        turns = {"body": (180.0, 0.0, 0.0), "insert": (180.0, 0.0, 0.0)}
        turns |= {k: (0.0, 90.0, 0.0) for k in self.parts if k.startswith("clamp")}
        return {k: v for k, v in turns.items() if k in self.parts}

    @property
    def membrane_parts(self) -> tuple[str, ...]:
        """The parts the membrane lies on (what a section cuts)."""
        return tuple(k for k in ("body", "insert") if k in self.parts)


def clamp_screws(design: Design) -> list[tuple[float, float]]:
    """(y, z) of the clamp screws, mm: two per side, a quarter length from each end."""
    f, m = design.finger, design.membrane
    z = f.edge_radius + m.clamp_plate_height / 2
    return [(-f.length / 4, z), (f.length / 4, z)]


def mount_holes(design: Design) -> list[float]:
    """Y of the mounting holes in the top face, mm."""
    f = design.finger
    if f.mount_hole_diameter <= 0:
        return []
    s = f.mount_hole_spacing / 2
    return [-s, s] if s > 0 else [0.0]


def build(design: Design) -> Finger:
    """Build every part of ``design`` as a build123d solid.

    A geometry the CAD kernel (OCCT) cannot make is a DesignError naming the part and
    the parameters behind it.

    Parameters
    ----------
    design : Design

    Returns
    -------
    Finger
        Its solids built, and how long that took.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> finger = fd.build(fd.Design(groove=fd.Groove("rect", 5.0, 2.0)))
    >>> round(finger.solids["body"].volume)  # mm³: the block less its groove and holes
    2497
    """
    if not isinstance(design, Design):
        raise TypeError(f"build() takes a fingerdesign.Design, not {type(design).__name__}")
    t0 = time.perf_counter()
    stage = ["the body", "finger.width, finger.length, finger.height, finger.edge_radius"]
    try:
        solids = _solids(design, stage)
    except DesignError:
        raise
    except Exception as err:  # OCCT's Standard_Failure and build123d's errors
        what = f"{type(err).__name__}: {err}".rstrip(": ")
        raise DesignError(
            f"{design.name}: the CAD kernel could not build {stage[0]} ({what}); check {stage[1]}"
        ) from err
    return Finger(design, solids, time.perf_counter() - t0)


def cached_build(design: Design) -> Finger:
    """``design``'s finger, its solids built only when something needs them.

    Its sections (:func:`section`, :func:`footprint`) and the report's view meshes are
    read from the section cache where the same geometry was cut before by the same code,
    and kept there where not (:mod:`fingerdesign._cache`: ``$FINGERDESIGN_CACHE``; ``off``
    turns it off); an export builds the solids. The commands and :func:`predict` take
    their fingers from here; :func:`build` builds at once and caches nothing.

    Parameters
    ----------
    design : Design

    Returns
    -------
    Finger
        A cached finger, its solids not yet built.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> finger = fd.cached_build(fd.Design(groove=fd.Groove("rect", 5.0, 2.0)))
    >>> finger.cached, finger.parts
    (True, ('body', 'clamp_left', 'clamp_right'))
    """
    if not isinstance(design, Design):
        raise TypeError(f"cached_build() takes a fingerdesign.Design, not {type(design).__name__}")
    return Finger(design, cached=True)


def _solids(design: Design, stage: list) -> dict:
    """The parts' solids; ``stage`` says which part is being made (for the errors)."""
    import build123d as bd

    f, g, m = design.finger, design.groove, design.membrane
    c, mn = bd.Align.CENTER, bd.Align.MIN
    body = bd.Box(f.width, f.length, f.height, align=(c, c, mn))
    if f.edge_radius > 0:
        bottom = body.edges().filter_by(bd.Axis.Y).group_by(bd.Axis.Z)[0]
        body = bd.fillet(bottom, f.edge_radius)
    cut = []
    if g is not None:
        stage[:] = ["the groove", "groove.shape, groove.width, groove.depth and its options"]
        cut.append(g.kind.cutter(bd, g, f.length + 2))
    stage[:] = ["the mount holes and clamp screws", "finger.mount_hole_*, membrane.clamp_screw_*"]
    for y in mount_holes(design):
        cut.append(
            bd.Pos(0, y, f.height - f.mount_hole_depth)
            * bd.Cylinder(f.mount_hole_diameter / 2, f.mount_hole_depth + 1, align=(c, c, mn))
        )
    screws = clamp_screws(design) if m.clamp_screw_diameter > 0 else []
    for y, z in screws:
        for side in (-1, 1):
            x = side * (f.width / 2 - m.clamp_screw_depth / 2 + 0.5)
            cut.append(
                bd.Pos(x, y, z)
                * bd.Rot(0, 90, 0)
                * bd.Cylinder(m.clamp_screw_diameter / 2, m.clamp_screw_depth + 1)
            )
    add = []
    for k, b in enumerate(design.bumps):
        stage[:] = [f"bump {k}", f"bump {k}: kind, diameter_x, diameter_y, height, x, y"]
        bump = b.kind is BumpKind.BUMP
        (add if bump else cut).append(b.form.solid(bd, b, downward=bump))
    stage[:] = ["the body's features", "the groove, bumps and holes together"]
    if add:
        body = body + add
    if cut:
        body = body - cut
    solids = {"body": body}
    if design.insert is not None:
        stage[:] = ["the insert", "insert.clearance, insert.recess, insert.groove_width"]
        ins = design.insert
        w = g.width - 2 * ins.clearance
        gd = design.insert_groove_depth
        if ins.flat:
            h = g.depth - ins.recess
            insert = bd.Pos(0, 0, ins.recess) * bd.Box(w, f.length, h, align=(c, c, mn))
            low = ins.recess
        else:  # its section (face, then up to the groove's ceiling) along the finger
            stage[:] = ["the insert", "insert.tilt, insert.profile or insert.crown_radius"]
            fx, fz = insert_outline(design)
            if ins.crown_radius:  # a true arc, through its ends and its centre
                half = w / 2
                e, mid = float(ins.face(half)), float(ins.face(0.0))
                wire = bd.Wire(
                    [
                        bd.Edge.make_three_point_arc((-half, e), (0.0, mid), (half, e)),
                        bd.Edge.make_line((half, e), (half, g.depth)),
                        bd.Edge.make_line((half, g.depth), (-half, g.depth)),
                        bd.Edge.make_line((-half, g.depth), (-half, e)),
                    ]
                )
                face = bd.Plane.XZ * bd.Face(wire)
            else:
                face = bd.Plane.XZ * bd.Polygon(*zip(fx, fz, strict=True), align=None)
            insert = bd.extrude(face, amount=f.length / 2, both=True)
            low = min(fz)
        insert = insert - bd.Pos(0, 0, low - 1) * bd.Box(
            ins.groove_width, f.length + 2, ins.recess + gd - low + 1, align=(c, c, mn)
        )
        solids["insert"] = insert
    t = m.clamp_plate_thickness
    stage[:] = ["the clamp plates", "membrane.clamp_plate_*, membrane.clamp_screw_diameter"]
    for name, side in (("clamp_left", -1), ("clamp_right", 1)):
        plate = bd.Pos(side * (f.width + t) / 2, 0, f.edge_radius) * bd.Box(
            t, f.length, m.clamp_plate_height, align=(c, c, mn)
        )
        for y, z in screws:
            plate = plate - bd.Pos(side * (f.width + t) / 2, y, z) * bd.Rot(0, 90, 0) * (
                bd.Cylinder(m.clamp_screw_diameter / 2, t + 2)
            )
        solids[name] = plate
    return solids


def insert_outline(design: Design) -> tuple[list, list]:
    """The insert's section before its own groove is cut: (x, z) around it, mm.

    Its face (flat, tilted, measured or crowned) from one side to the other, then up its sides to
    the groove's ceiling.
    """
    g, ins = design.groove, design.insert
    half = g.width / 2 - ins.clearance
    xs, zs = ins.face_between(-half, half)
    return [*xs, half, -half], [*zs, g.depth, g.depth]


def expected_section_area(design: Design, part: str, y: float) -> float:
    """The exact area (mm^2) of a part's section at y, from the design alone.

    It checks OCCT's sections: a partial section comes out short.
    """
    f, g, m = design.finger, design.groove, design.membrane
    if part == "insert":
        ins = design.insert
        w = g.width - 2 * ins.clearance
        if ins.flat:
            return w * (g.depth - ins.recess) - ins.groove_width * design.insert_groove_depth
        # Beside its own groove, face to ceiling; over it, the bridge above that groove.
        half, gw = w / 2, ins.groove_width / 2
        sides = ins.face_area(-half, -gw, g.depth) + ins.face_area(gw, half, g.depth)
        return sides + 2 * gw * (g.depth - ins.recess - design.insert_groove_depth)
    r = f.edge_radius
    area = f.width * f.height - 2 * r * r * (1 - math.pi / 4)
    if g is not None:
        area -= g.kind.area(g)
    for yh in mount_holes(design):
        dy = y - yh
        rh = f.mount_hole_diameter / 2
        if abs(dy) < rh:
            area -= 2 * math.sqrt(rh * rh - dy * dy) * f.mount_hole_depth
    if m.clamp_screw_diameter > 0:
        rs = m.clamp_screw_diameter / 2
        for ys, _ in clamp_screws(design):
            dy = y - ys
            if abs(dy) < rs:
                area -= 2 * (2 * math.sqrt(rs * rs - dy * dy)) * m.clamp_screw_depth
    for b in design.bumps:
        seg = b.form.section_area(b, y)
        area += seg if b.kind is BumpKind.BUMP else -seg
    return area
