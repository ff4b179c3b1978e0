"""Surfaces from 3-D geometry: meshes, build123d solids and height maps to scan.

A prediction asks a surface for its section across the groove at each strip's y and
for the lift each of its features gives the finger's footprint
(:class:`strainmodel.Surface`). A mesh answers the first exactly: the section of its
upward-facing triangles by the plane, their upper envelope (what a membrane pressed
from above can touch; the plate under an overhang is hidden), a polyline within the
mesh's chord error of the true section. Its features are found on the mesh rasterised
on a grid of ``pitch`` (each grid row an exact section sampled at the grid's columns:
:class:`strainmodel.HeightMap`'s connected regions), and each one's lift is exact for
the mesh (:meth:`MeshSurface.lifts_at`).

Placement: the geometry's bounding-box corner (its least x and y) goes to ``origin``
(rig mm), so a plate exported by ``fingerdesign plate`` sits as its ``NAME.plate.json``
does at the same origin; heights are measured from the surface's lowest point (a
plate's top face).
"""

from __future__ import annotations

import math
import struct
import warnings
from pathlib import Path

import numpy as np

import strainmodel as sm

from ._errors import DesignError

__all__ = ["MeshSurface", "load_surface", "surface_of_solid", "surface_record"]

MESH_SUFFIXES = (".stl", ".3mf", ".obj", ".ply", ".off", ".glb")
MAP_SUFFIXES = (".npy", ".csv", ".txt", ".png", ".tif", ".tiff", ".jpg", ".jpeg")
MAX_TRIANGLES = 5_000_000  #: in one mesh surface (its triangles alone take 360 MB)
MAX_HEIGHT = 1000.0  #: mm: the most a height map's sample may stand off the plate
MAX_EXTENT = 10_000.0  #: mm: the farthest a mesh's vertex may lie from its file's origin
MAX_SURFACE_BYTES = 2 << 30  #: a surface file's largest size
MAX_TEXT_MAP_BYTES = 512 << 20  #: a height map written as text (CSV) may be this large


def _slice(tri: np.ndarray, ys: np.ndarray):
    """Segments (plane, xa, za, xb, zb) where the planes y = ``ys`` cut triangles ``tri``.

    ``tri`` (n, 3, 3); ``ys`` ascending. Each triangle meets only the planes between its
    least and greatest y (sorted searches), so the work grows with the triangles plus
    the crossings, not with their product (trimesh's multiplane section visits every
    triangle for every plane).
    """
    y = tri[:, :, 1]
    lo = np.searchsorted(ys, y.min(axis=1), side="left")
    hi = np.searchsorted(ys, y.max(axis=1), side="right")
    n = hi - lo
    t_idx = np.repeat(np.arange(tri.shape[0]), n)
    p_idx = np.repeat(lo, n) + (np.arange(t_idx.size) - np.repeat(np.cumsum(n) - n, n))
    yp = ys[p_idx]
    v = tri[t_idx]  # (m, 3, 3)
    pts_x, pts_z, ok = [], [], []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        # Each edge from its end of least y: the two triangles that share an edge cut it
        # at the very same point (no hairline cracks in the section).
        flip = (v[:, b, 1] < v[:, a, 1])[:, None]
        pa = np.where(flip, v[:, b], v[:, a])
        pb = np.where(flip, v[:, a], v[:, b])
        d = pb[:, 1] - pa[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (yp - pa[:, 1]) / d
        good = (d != 0) & (t >= 0.0) & (t <= 1.0)
        t = np.where(good, t, 0.0)
        pts_x.append(pa[:, 0] + t * (pb[:, 0] - pa[:, 0]))
        pts_z.append(pa[:, 2] + t * (pb[:, 2] - pa[:, 2]))
        ok.append(good)
    px, pz, ok_ = np.stack(pts_x, 1), np.stack(pts_z, 1), np.stack(ok, 1)
    # The segment runs between the least and greatest x of the crossing points.
    big = np.where(ok_, px, np.inf)
    i0 = np.argmin(big, axis=1)
    i1 = np.argmax(np.where(ok_, px, -np.inf), axis=1)
    r = np.arange(px.shape[0])
    keep = ok_.any(axis=1)
    return (p_idx[keep], px[r, i0][keep], pz[r, i0][keep], px[r, i1][keep], pz[r, i1][keep])


def _sections(tri: np.ndarray, ys: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The upper envelope (x, z) of ``tri``'s section at each of ``ys`` (sorted).

    z = -inf where nothing is cut; all the planes' envelopes in one pass (each plane's
    segments moved along x out of the others' way).
    """
    return _envelopes(*_slice(tri, ys), len(ys))


def _envelopes(k, xa, za, xb, zb, m: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The upper envelope (x, z) of each of ``m`` sets of segments, set ``k`` of each.

    All in one pass: set k's x moved by k * span, span a power of two, so adding and
    taking away a multiple of it rounds monotonically and takes away exactly, the sets'
    bands never overlap and each envelope is computed once, consistently (z = -inf where
    a set covers nothing; its hairline cracks closed).
    """
    if not k.size:
        return [(np.zeros(0), np.zeros(0)) for _ in range(m)]
    reach = float(max(np.abs(xa).max(), np.abs(xb).max()))
    span = 2.0 ** (int(np.ceil(np.log2(reach + 1.0))) + 1)
    ex, ez = sm.segment_envelope(xa + k * span, za, xb + k * span, zb, crack=1e-6)
    plane = np.clip(np.rint(ex / span).astype(int), 0, m - 1)
    cuts = np.searchsorted(plane, np.arange(m + 1))
    return [(ex[cuts[i] : cuts[i + 1]] - i * span, ez[cuts[i] : cuts[i + 1]]) for i in range(m)]


class MeshSurface(sm.HeightMap):
    """A triangle mesh as a surface to scan (mm, z up; see the module's notes).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    pitch : float, mm
        Of the grid its features are found on (0.05 mm: well inside a braille dot's
        size); sections and lifts are exact.
    origin : (x, y), mm
        Where the mesh's least x and y go.
    name : str

    Examples
    --------
    >>> import trimesh, fingerdesign as fd
    >>> box = trimesh.creation.box((4.0, 4.0, 1.0))
    >>> s = fd.MeshSurface(box, pitch=0.5)
    >>> s.features, s.extent  # a flat top: no features
    (0, (0.0, 4.0, 0.0, 4.0))
    """

    def __init__(self, mesh, pitch: float = 0.05, origin=(0.0, 0.0), name: str = "mesh"):
        tri = np.asarray(getattr(mesh, "triangles", None), dtype=float)
        if tri.ndim != 3 or tri.shape[1:] != (3, 3) or not tri.shape[0]:
            raise DesignError(f"surface {name!r}: {mesh!r} is not a triangle mesh")
        if tri.shape[0] > MAX_TRIANGLES:
            raise DesignError(
                f"surface {name!r}: {tri.shape[0]} triangles is more than {MAX_TRIANGLES}"
            )
        if not np.isfinite(tri).all():
            raise DesignError(f"surface {name!r}: its vertices must be finite (mm)")
        p = float(pitch) if isinstance(pitch, int | float) and not isinstance(pitch, bool) else -1
        if not p > 0 or not np.isfinite(p):
            raise DesignError(f"surface {name!r}: pitch={pitch!r} mm must be a number > 0")
        try:
            ox, oy = (float(v) for v in origin)
        except (TypeError, ValueError) as err:
            raise DesignError(f"surface {name!r}: origin={origin!r} must be (x, y) in mm") from err
        e1 = tri[:, 1] - tri[:, 0]
        e2 = tri[:, 2] - tri[:, 0]
        nz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]  # z of the (unnormalised) normal
        tri = tri[nz > 0]  # what faces up: what a membrane from above can meet
        lo = np.asarray(mesh.bounds[0], dtype=float)
        tri = tri - np.array([lo[0] - ox, lo[1] - oy, 0.0])
        self._tri = tri
        (x0, y0, _), (x1, y1, _) = mesh.bounds - np.array([lo[0] - ox, lo[1] - oy, 0.0])
        nx = int(np.floor((x1 - x0) / p + 1e-9)) + 1
        ny = int(np.floor((y1 - y0) / p + 1e-9)) + 1
        if nx * ny > sm.HeightMap.MAX_PIXELS:
            raise DesignError(
                f"surface {name!r}: a {p:g} mm grid over {x1 - x0:g} x {y1 - y0:g} mm is "
                f"{nx} x {ny} samples, more than {sm.HeightMap.MAX_PIXELS} (a coarser pitch)"
            )
        xs = x0 + p * np.arange(max(nx, 2))
        ys = y0 + p * np.arange(max(ny, 2))
        grid = np.full((ys.size, xs.size), -np.inf)
        for i, (ex, ez) in enumerate(_sections(tri, ys)):
            if ex.size >= 2:
                grid[i] = sm.Profile(ex, np.where(np.isfinite(ez), ez, -1e300)).upper(xs)
        floor = grid[grid > -1e299].min(initial=np.inf)
        if not np.isfinite(floor):
            raise DesignError(f"surface {name!r}: nothing in it faces up")
        grid = np.where(grid > -1e299, grid, floor)
        super().__init__(grid, p, origin=(x0, y0), name=name)
        self._features_of_mesh()

    def _features_of_mesh(self) -> None:
        """Each 3-D feature's upward triangles, and the edges its band maxima can lie on.

        A triangle belongs to the feature the grid labels under its highest corner (or
        next to it); one at the base belongs to none. Over a band of y the highest point
        at an x lies on the band's ends or on an edge that is a ridge along y (both its
        triangles fall away from it in y), a boundary of the upward faces, or an edge
        along y: only those edges are kept (a dot's few dozen of its thousands).
        """
        import trimesh
        from scipy import ndimage

        tri = self._tri
        n = tri.shape[0]
        top = np.argmax(tri[:, :, 2], axis=1)
        hx, hy = tri[np.arange(n), top, 0], tri[np.arange(n), top, 1]
        ny, nx = self.z.shape
        r = np.clip(np.rint((hy - self.y0) / self.dy).astype(int), 0, ny - 1)
        c = np.clip(np.rint((hx - self.x0) / self.dx).astype(int), 0, nx - 1)
        lab = self.labels[r, c]
        near = ndimage.maximum_filter(self.labels, size=3)[r, c]
        lab = np.where(lab > 0, lab, near) - 1
        raised = tri[:, :, 2].max(axis=1) - self.base_level > self.threshold
        feat = np.where(raised, lab, -1)
        mesh = trimesh.Trimesh(tri.reshape(-1, 3), np.arange(3 * n).reshape(-1, 3), process=False)
        mesh.merge_vertices()
        v = mesh.vertices
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        gy = -normal[:, 1] / normal[:, 2]  # dz/dy on each (upward) face
        centre = tri.mean(axis=1)
        pairs, shared = mesh.face_adjacency, mesh.face_adjacency_edges
        a, b = v[shared[:, 0]], v[shared[:, 1]]
        d = b - a
        plan = np.c_[-d[:, 1], d[:, 0]]
        plan *= np.where(plan[:, 1] < 0, -1.0, 1.0)[:, None]  # towards +y
        keep = np.abs(d[:, 0]) <= 1e-12 * (1.0 + np.abs(a[:, 0]))  # along y
        ridge = np.ones(len(pairs), dtype=bool)
        for j in (0, 1):
            f = pairs[:, j]
            side = np.einsum("ij,ij->i", centre[f, :2] - a[:, :2], plan)
            ridge &= np.where(side > 0, gy[f] <= 1e-9, gy[f] >= -1e-9)
        keep |= ridge
        edges = [(a[keep], b[keep], np.maximum(feat[pairs[keep, 0]], feat[pairs[keep, 1]]))]
        lone = trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)
        if len(lone):
            e = mesh.edges_sorted[lone]
            edges.append((v[e[:, 0]], v[e[:, 1]], feat[mesh.edges_face[lone]]))
        ea = np.concatenate([x[0] for x in edges])
        eb = np.concatenate([x[1] for x in edges])
        ef = np.concatenate([x[2] for x in edges])
        self._feature_tri = [tri[feat == k] for k in range(self.features)]
        self._feature_edges = [(ea[ef == k], eb[ef == k]) for k in range(self.features)]

    def varied(self, offset=(0.0, 0.0), rotation_deg: float = 0.0, heights=None):
        """The mesh as it might really lie, on the same grid.

        Turned by ``rotation_deg`` about its corner (x0, y0), then moved by ``offset`` (mm).
        The turned mesh (its grid and features found afresh) is kept for the next call
        with the same turn: a fit varies the offset far more often than the turn.

        Parameters
        ----------
        offset : (dx, dy), mm
        rotation_deg : float, deg
        heights : None
            For plates of dots; a mesh has none (anything but None or empty is refused).

        Returns
        -------
        MeshSurface
        """
        if heights is not None and np.size(heights):
            raise DesignError(f"surface {self.name!r} has no dots to give heights to")
        deg = float(rotation_deg)
        kept = self.__dict__.get("_turn")
        if kept is None or kept[0] != deg:
            kept = (deg, self._turned(deg))
            self._turn = kept
        return kept[1]._moved(float(offset[0]), float(offset[1]))

    def _turned(self, deg: float) -> MeshSurface:
        """The mesh turned by ``deg`` about its corner, its corner where it then lies."""
        import trimesh

        th = math.radians(deg)
        c, s_ = math.cos(th), math.sin(th)
        t = self._tri.copy()
        x, y = t[:, :, 0] - self.x0, t[:, :, 1] - self.y0
        t[:, :, 0] = self.x0 + c * x - s_ * y
        t[:, :, 1] = self.y0 + s_ * x + c * y
        mesh = trimesh.Trimesh(t.reshape(-1, 3), np.arange(t.shape[0] * 3).reshape(-1, 3),
                               process=False)  # fmt: skip
        lo = mesh.bounds[0]
        return MeshSurface(mesh, self.dx, (lo[0], lo[1]), self.name)

    def _moved(self, ox: float, oy: float) -> MeshSurface:
        """The same surface moved by (``ox``, ``oy``) mm: its grid, features and mesh."""
        import copy

        out = copy.copy(self)
        out.__dict__.pop("_turn", None)
        shift = np.array([ox, oy, 0.0])
        out.x0, out.y0 = self.x0 + ox, self.y0 + oy
        out.xs = self.xs + ox
        out._tri = self._tri + shift
        out._feature_tri = [t + shift for t in self._feature_tri]
        out._feature_edges = [(a + shift, b + shift) for a, b in self._feature_edges]
        return out

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_turn", None)  # (a cache: not sent to a fit's workers)
        return state

    def section(self, y: float, lo: float, hi: float) -> sm.Profile:
        """The mesh's exact section at ``y`` (its upper envelope), covering ``lo``..``hi``.

        Parameters
        ----------
        y : float, mm
        lo, hi : float, mm
            The range of x the profile covers.

        Returns
        -------
        strainmodel.Profile
            Heights above the surface's base, mm.
        """
        return self.sections([y], lo, hi)[0]

    def sections(self, ys, lo: float, hi: float) -> list[sm.Profile]:
        """:meth:`section` at each of ``ys`` (mm), in one pass over the mesh.

        Heights within the grid's ``threshold`` of the base are the base (an STL's
        single-precision vertices put a plate's top a few 1e-7 mm either side).

        Parameters
        ----------
        ys : array_like, mm
        lo, hi : float, mm
            The range of x each profile covers.

        Returns
        -------
        list of strainmodel.Profile
            One per y, in the order given.
        """
        ys = np.asarray(ys, dtype=float).reshape(-1)
        order = np.argsort(ys)
        out: list = [None] * ys.size
        for i, (ex, ez) in zip(order, _sections(self._tri, ys[order]), strict=True):
            if ex.size < 2:
                ex, ez = np.array([lo, hi]), np.full(2, self.base_level)
            z = np.where(np.isfinite(ez), ez - self.base_level, 0.0)
            out[i] = sm.HeightMap.section_profile(
                ex, np.where(z > self.threshold, z, 0.0), lo, hi, self.name
            )
        return out

    def lifts_at(self, footprint, ys, xs, offset: float = 0.0, tolerance: float = 1e-4) -> list:
        """Each feature's riding lift at each row, exact for the mesh.

        Per feature and band, the highest of the mesh over the band's range of y at each
        x: the upper envelope of its kept edges clipped to the range and of its sections
        at the range's ends (:meth:`_features_of_mesh`), every row in one envelope; then
        the exact lift of the band's section over it.

        Parameters
        ----------
        footprint : strainmodel.Footprint
            The finger's bottom.
        ys : array_like, mm
            The rows: y of the footprint's centre.
        xs : array_like, mm
            X of the footprint's centre.
        offset : float, mm
            A membrane's offset (half its thickness): the features grown by it.
        tolerance : float, mm
            How closely grown curves are sampled.

        Returns
        -------
        list of (ndarray of int, ndarray of shape (k, len(xs)))
            Per row: the features near it, and the lift each gives at each x, mm (-inf
            where it is out of reach).
        """
        ys, xs = np.asarray(ys, dtype=float), np.asarray(xs, dtype=float)
        ids: list[list] = [[] for _ in ys]
        rows_out: list[list] = [[] for _ in ys]
        for k in range(self.features):
            tri = self._feature_tri[k]
            if not len(tri):
                continue
            ea, eb = self._feature_edges[k]
            ty0, ty1 = float(tri[:, :, 1].min()), float(tri[:, :, 1].max())
            tx0, tx1 = float(tri[:, :, 0].min()), float(tri[:, :, 0].max())
            out = np.full((ys.size, xs.size), -np.inf)
            for y0, y1, prof in footprint.bands:
                lo, hi = ys + y0, ys + y1
                rows = np.flatnonzero((hi >= ty0) & (lo <= ty1))
                fx0, fx1 = prof.span
                sel = np.flatnonzero((tx1 > fx0 + xs) & (tx0 < fx1 + xs))
                if not rows.size or not sel.size:
                    continue
                for i, (ex, ez) in zip(
                    rows, _band_maxima(tri, ea, eb, lo[rows], hi[rows]), strict=True
                ):
                    if ex.size < 2:
                        continue
                    z = np.maximum(np.where(np.isfinite(ez), ez - self.base_level, 0.0), 0.0)
                    # the base beyond the feature (a profile's ends are held past them)
                    ex, z = np.r_[ex[0], ex, ex[-1]], np.r_[0.0, z, 0.0]
                    h = self._band_lift(prof, ex, z, xs[sel], offset, tolerance)
                    out[i, sel] = np.maximum(out[i, sel], h)
            for i in np.flatnonzero(np.isfinite(out).any(axis=1)):
                ids[i].append(k)
                rows_out[i].append(out[i])
        return [
            (np.array(d, dtype=int), np.array(r) if r else np.zeros((0, xs.size)))
            for d, r in zip(ids, rows_out, strict=True)
        ]

    def feature_lifts(self, footprint, y: float, xs, offset: float = 0.0, tolerance: float = 1e-4):
        """(ids, lifts): :meth:`lifts_at` at ``y`` alone, exact for the mesh.

        Parameters
        ----------
        footprint : strainmodel.Footprint
            The finger's bottom, centred at (``xs``, ``y``).
        y : float, mm
        xs : array_like of shape (n,), mm
        offset : float, mm
            A membrane's offset (half its thickness): the features grown by it.
        tolerance : float, mm
            How closely grown curves are sampled.

        Returns
        -------
        ids : ndarray of int
            The features near the finger.
        lifts : ndarray of shape (len(ids), n), mm
            -inf where the feature is out of reach.
        """
        return self.lifts_at(footprint, [y], xs, offset, tolerance)[0]

    def sections_at(self, ys, lo: float, hi: float) -> list:
        """(section, ids) at each of ``ys``: the sections cut from the mesh in one pass.

        Parameters
        ----------
        ys : array_like, mm
            The y of each section.
        lo, hi : float, mm
            The range of x each section covers.

        Returns
        -------
        list of (strainmodel.Profile, list of int)
            Per y, in the order given: :meth:`sections`' profile and the feature of each of
            its runs (as :meth:`~strainmodel.HeightMap.section_features` gives them).
        """
        return [
            self._with_ids(sec, float(y))
            for y, sec in zip(ys, self.sections(ys, lo, hi), strict=True)
        ]


def _band_maxima(tri, ea, eb, lo, hi) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per range [lo[i], hi[i]] of y: the upper envelope (x, z) of the mesh over it.

    From the edges ``ea``-``eb`` (those a maximum over y can lie on) clipped to the range,
    and the sections of the triangles ``tri`` at its two ends; all ranges in one
    envelope, each moved along x out of the others' way (as :func:`_sections`).
    """
    m, ne = lo.size, ea.shape[0]
    segs = []
    if ne:
        dy = eb[:, 1] - ea[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[:, None] - ea[None, :, 1]) / dy[None, :]
            tb = (hi[:, None] - ea[None, :, 1]) / dy[None, :]
        flat = dy == 0
        inside = (ea[:, 1] >= lo[:, None]) & (ea[:, 1] <= hi[:, None])
        t0 = np.where(flat, np.where(inside, 0.0, 1.0), np.clip(np.minimum(ta, tb), 0.0, 1.0))
        t1 = np.where(flat, np.where(inside, 1.0, 0.0), np.clip(np.maximum(ta, tb), 0.0, 1.0))
        r, e = np.nonzero(t1 > t0)
        d = eb[e] - ea[e]
        p0 = ea[e] + t0[r, e, None] * d
        p1 = ea[e] + t1[r, e, None] * d
        segs.append((r, p0[:, 0], p0[:, 2], p1[:, 0], p1[:, 2]))
    ends = np.concatenate([lo, hi])
    order = np.argsort(ends, kind="stable")
    k, xa, za, xb, zb = _slice(tri, ends[order])
    segs.append((order[k] % m, xa, za, xb, zb))
    return _envelopes(*(np.concatenate(v) for v in zip(*segs, strict=True)), m)


def surface_of_solid(solid, tolerance: float = 0.01, pitch: float = 0.05, origin=(0.0, 0.0),
                     name: str = "solid") -> MeshSurface:  # fmt: skip
    """A build123d solid as a surface: meshed within ``tolerance`` mm, then as a mesh.

    Parameters
    ----------
    solid : build123d Part or Solid
        mm.
    tolerance : float, mm
        The mesh's chord error.
    pitch : float, mm
        Of the grid its features are found on.
    origin : (x, y), mm
        Where the solid's least x and y go.
    name : str

    Returns
    -------
    MeshSurface

    Examples
    --------
    >>> import fingerdesign as fd
    >>> plate = fd.build_plate(fd.PlateSpec(fiducials=False))["plate"]
    >>> fd.surface_of_solid(plate, pitch=0.5).extent
    (0.0, 40.0, 0.0, 25.0)
    """
    import export

    return MeshSurface(export.to_trimesh(solid, tolerance, name), pitch, origin, name)


def load_surface(path, origin=(0.0, 0.0), pitch: float | None = None,
                 height_scale: float = 1.0) -> sm.Surface:  # fmt: skip
    """The surface a file holds, placed with its corner at ``origin`` (mm).

    A mesh (STL, 3MF, OBJ, PLY, OFF, GLB; read with trimesh) becomes a
    :class:`MeshSurface` on a grid of ``pitch`` (default 0.05 mm). A height map, a
    2-D array of heights (``.npy``; ``.csv`` / ``.txt``: rows of numbers; an image:
    grey levels) times ``height_scale`` mm, its samples ``pitch`` mm apart (required),
    becomes a :class:`strainmodel.HeightMap`; its first row is the least y.

    Parameters
    ----------
    path : path-like
        A mesh or a height map (by its suffix).
    origin : (x, y), mm
        Where the surface's corner (least x and y) goes.
    pitch : float or None, mm
        A mesh's grid (None: 0.05 mm); a height map's samples' spacing (required).
    height_scale : float, mm
        A height map's value times this is its height.

    Returns
    -------
    MeshSurface or strainmodel.HeightMap

    Examples
    --------
    A profilometer's grid saved with numpy, 0.5 mm between samples:

    >>> import numpy as np, pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "trace.npy"
    >>> z = np.zeros((20, 30)); z[8:12, 10:14] = 0.4
    >>> np.save(path, z)
    >>> fd.load_surface(path, origin=(5.0, 0.0), pitch=0.5).extent
    (5.0, 19.5, 0.0, 9.5)
    """
    import rig

    p = Path(path)
    suffix = p.suffix.lower()
    rig.check_input(p, "surface file", DesignError, MAX_SURFACE_BYTES)  # what it is, its size
    if suffix in MESH_SUFFIXES:
        import trimesh

        try:  # (what trimesh warns of, reading nonsense, is its own: the checks below say)
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                # unprocessed first: trimesh's processing drops non-finite vertices' faces
                mesh = trimesh.load(str(p), force="mesh", process=False)
        except Exception as err:  # trimesh raises what its loaders raise
            raise DesignError(f"surface file {str(p)!r} cannot be read as a mesh: {err}") from err
        if not len(getattr(mesh, "faces", ())):
            raise DesignError(f"surface file {str(p)!r} holds no triangles")
        bad = ~np.isfinite(mesh.vertices).all(axis=1)
        if bad.any():
            raise DesignError(
                f"surface file {str(p)!r}: {int(bad.sum())} of its vertices are not finite "
                f"(the first: vertex {int(np.argmax(bad))})"
            )
        far = float(np.abs(mesh.vertices).max())
        if far > MAX_EXTENT:
            raise DesignError(
                f"surface file {str(p)!r} reaches {far:.3g} mm from its origin, more than "
                f"{MAX_EXTENT:g} mm (are its units mm?)"
            )
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            mesh.process()  # as trimesh.load would: duplicate vertices merged
            _outwards(mesh)
        return MeshSurface(mesh, 0.05 if pitch is None else pitch, origin, p.stem)
    if suffix not in MAP_SUFFIXES:
        raise DesignError(
            f"surface file {str(p)!r}: {suffix or 'no suffix'} is neither a mesh "
            f"({', '.join(MESH_SUFFIXES)}) nor a height map ({', '.join(MAP_SUFFIXES)})"
        )
    if pitch is None:
        raise DesignError(f"surface file {str(p)!r}: a height map needs its pitch (mm)")
    try:
        _samples_before_decoding(p, suffix)
        if suffix == ".npy":
            z = np.load(p, allow_pickle=False)
        elif suffix in (".csv", ".txt"):
            rig.check_input(p, "surface file", DesignError, MAX_TEXT_MAP_BYTES)
            with warnings.catch_warnings():  # an empty file is refused below, in one line
                warnings.simplefilter("ignore", UserWarning)
                z = np.loadtxt(p, delimiter="," if suffix == ".csv" else None, ndmin=2)
        else:
            import matplotlib.image

            z = np.asarray(matplotlib.image.imread(p), dtype=float)
            if z.ndim == 3:  # colour: its grey level
                z = z[..., :3].mean(axis=2)
    except (OSError, ValueError, EOFError, MemoryError, SyntaxError) as err:
        why = str(err) or type(err).__name__
        raise DesignError(f"surface file {str(p)!r} cannot be read as a height map: {why}") from err
    s = height_scale
    if isinstance(s, bool) or not isinstance(s, int | float) or not np.isfinite(s) or s <= 0:
        raise DesignError(f"height_scale={height_scale!r} mm must be a number > 0")
    if z.dtype.kind in "iuf":  # the height map refuses other kinds of value, naming them
        z = z * float(s)
        big = np.abs(z) > MAX_HEIGHT  # not NaN: the height map names it
        if big.any():
            i, j = np.unravel_index(int(np.argmax(big)), z.shape)
            raise DesignError(
                f"surface file {str(p)!r}: z[{i}, {j}]={z[i, j]:g} mm is more than "
                f"{MAX_HEIGHT:g} mm from the plate (its heights in mm, times height_scale)"
            )
    try:
        return sm.HeightMap(z, pitch, origin, name=p.stem)
    except (sm.ParameterError, TypeError) as err:
        raise DesignError(f"surface file {str(p)!r}: {err}") from err


def _samples_before_decoding(p: Path, suffix: str) -> None:
    """Refuse a height map whose header claims more samples than one may hold.

    Read from the header alone (a .npy's, an image's), before anything is decoded: a few
    bytes can claim a grid that would not fit in memory.
    """
    if suffix == ".npy":
        fmt = np.lib.format
        with p.open("rb") as fh:
            try:
                version = fmt.read_magic(fh)
                read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
                shape, _, _ = read(fh)
            except (ValueError, EOFError, SyntaxError) as err:
                raise ValueError(f"not a .npy array ({err or 'it is empty'})") from err
        n = int(np.prod(shape, dtype=object)) if shape else 1
    elif suffix in (".csv", ".txt"):
        return
    else:
        with p.open("rb") as fh:
            head = fh.read(24)
        if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
            w, h = struct.unpack(">II", head[16:24])  # (a PNG's size: its first chunk's)
        else:
            from PIL import Image

            try:
                with Image.open(p) as im:  # (the header only: nothing decoded yet)
                    w, h = im.size
            except Exception as err:  # Pillow raises what its readers raise
                raise ValueError(f"not an image ({err})") from err
        n = int(w) * int(h)
    if n > sm.HeightMap.MAX_PIXELS:
        raise ValueError(f"it claims {n} samples, more than {sm.HeightMap.MAX_PIXELS}")


def _outwards(mesh) -> None:
    """Turn an inside-out mesh the right way out.

    A closed one by its volume's sign, an open one by its faces' mean normal (which faces
    up on a surface seen from above).
    """
    import trimesh

    if mesh.is_watertight:
        if mesh.volume < 0:
            mesh.invert()
        return
    trimesh.repair.fix_winding(mesh)
    if float((mesh.area_faces * mesh.face_normals[:, 2]).sum()) < 0:
        mesh.invert()


def surface_record(path, origin=(0.0, 0.0), pitch: float | None = None,
                   height_scale: float = 1.0) -> dict:  # fmt: skip
    """The record of a surface file placed at ``origin``: what a prediction takes.

    As its plate (:func:`fingerdesign.plate_of` loads it with :func:`load_surface`). The
    file is read once here, so that a bad one is refused before any work.

    Parameters
    ----------
    path : path-like
        The surface file.
    origin : (x, y), mm
    pitch : float or None, mm
    height_scale : float, mm
        As :func:`load_surface`.

    Returns
    -------
    dict
        ``surface`` (the file's absolute path), ``name``, ``origin``, ``pitch`` and
        ``height_scale``.

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile, fingerdesign as fd
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "trace.npy"
    >>> np.save(path, np.zeros((4, 4)))
    >>> rec = fd.surface_record(path, origin=(2.0, 3.0), pitch=0.5)
    >>> rec["name"], rec["origin"], rec["pitch"]
    ('trace', [2.0, 3.0], 0.5)
    """
    p = Path(path)
    surface = load_surface(p, origin, pitch, height_scale)
    return {
        "surface": str(p.resolve()),
        "name": surface.name,
        "origin": [float(v) for v in origin],
        "pitch": None if pitch is None else float(pitch),
        "height_scale": float(height_scale),
    }
