"""Export a finger's parts for printing (STL, 3MF) and for CAD (STEP), with a manifest."""

from __future__ import annotations

import json
import math
import os
import tempfile
from importlib import metadata as importlib_metadata
from pathlib import Path

from ._errors import ExportParameterError, MeshDefect, WriteError
from ._mesh import check_mesh, check_tolerance, tessellate
from ._writers import atomic_write, check_not_input, sha256, to_3mf_bytes, to_stl_bytes

__all__ = ["FORMATS", "check_options", "export_parts", "printable", "to_trimesh", "write_set"]

FORMATS = ("stl", "3mf", "step")
GAP = 5.0  # mm between parts on the bed
_PACKAGES = (
    "fingerdesign",
    "build123d",
    "cadquery-ocp-novtk",
    "trimesh",
    "manifold3d",
    "lib3mf",
    "numpy",
)


def check_formats(formats) -> tuple[str, ...]:
    if isinstance(formats, str):
        formats = [f.strip() for f in formats.split(",") if f.strip()]
    out = tuple(str(f).lower() for f in formats)
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ExportParameterError(
            f"formats={','.join(out) or '(none)'} must be a comma-separated choice of "
            f"{', '.join(FORMATS)}"
        )
    return out


def check_options(tolerance, formats, out_dir) -> tuple[float, tuple[str, ...], Path]:
    """Check export options before any work.

    Parameters
    ----------
    tolerance : float, mm
        The meshes' chord error, 0.0001 to 1 mm.
    formats : sequence of str
        Of "stl", "3mf", "step".
    out_dir : path-like
        A directory, or where one will be made.

    Returns
    -------
    (float, tuple of str, Path)
        The checked tolerance, formats and directory.

    Examples
    --------
    >>> import export
    >>> export.check_options(0.01, ["stl", "3mf"], "out")
    (0.01, ('stl', '3mf'), PosixPath('out'))
    >>> export.check_options(5, ["stl"], "out")
    Traceback (most recent call last):
    ...
    export._errors.ExportParameterError: tolerance=5 mm ...
    """
    tol = check_tolerance(tolerance)
    fmts = check_formats(formats)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise WriteError(f"cannot write into {str(out)!r}: it is a file, not a directory")
    return tol, fmts, out


def printable(shape, turn=(0.0, 0.0, 0.0)):
    """The part turned to print and laid with its lowest face on the bed (z = 0).

    Centred in x and y, in mm.

    Parameters
    ----------
    shape : build123d shape
    turn : (float, float, float), degrees
        About x, y and z: the part's print orientation, which its maker knows.

    Returns
    -------
    build123d shape

    Examples
    --------
    >>> import build123d as bd, export
    >>> bb = export.printable(bd.Box(10, 4, 2), turn=(90, 0, 0)).bounding_box()
    >>> [round(v, 6) + 0.0 for v in (bb.min.Z, bb.max.Z, bb.min.X, bb.max.X)]
    [0.0, 4.0, -5.0, 5.0]
    """
    import build123d as bd

    rx, ry, rz = (float(v) for v in turn)
    turned = bd.Rot(rx, ry, rz) * shape if (rx, ry, rz) != (0.0, 0.0, 0.0) else shape
    bb = turned.bounding_box()
    return bd.Pos(-bb.center().X, -bb.center().Y, -bb.min.Z) * turned


def to_trimesh(part, tolerance: float = 0.01, name: str = "part"):
    """A build123d part (any solid) as a checked ``trimesh.Trimesh``, in mm.

    The mesh's chord error is at most ``tolerance`` (mm, 0.0001 to 1; measured against
    the exact surfaces, ``mesh.metadata["chord_error_mm"]``), and it is a watertight,
    consistently wound, manifold solid of the part's volume, or :class:`MeshDefect`
    names ``name`` and what is wrong. The mesh keeps the part's coordinates (use
    :func:`printable` first for a print orientation).

    Parameters
    ----------
    part : build123d Part or Solid
        mm.
    tolerance : float, mm
    name : str
        For the messages.

    Returns
    -------
    trimesh.Trimesh

    Examples
    --------
    >>> import build123d as bd, export
    >>> mesh = export.to_trimesh(bd.Box(10, 10, 2), tolerance=0.01, name="plate")
    >>> mesh.is_watertight, round(float(mesh.volume), 6)
    (True, 200.0)
    """
    tol = check_tolerance(tolerance)
    try:
        mesh = tessellate(part, tol)
    except MeshDefect as err:
        raise MeshDefect(name, err.defect) from err
    check_mesh(mesh, name, float(part.volume), float(part.area), tol)
    return mesh


def _layout(parts: dict, turns: dict) -> dict:
    """Printable parts side by side along x, GAP apart."""
    import build123d as bd

    out, cursor = {}, 0.0
    for name, shape in parts.items():
        p = printable(shape, turns.get(name, (0.0, 0.0, 0.0)))
        bb = p.bounding_box()
        out[name] = bd.Pos(cursor - bb.min.X, 0, 0) * p
        cursor += bb.max.X - bb.min.X + GAP
    return out


def _versions() -> dict:
    out = {}
    for pkg in _PACKAGES:
        try:
            out[pkg] = importlib_metadata.version(pkg)
        except importlib_metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _step_bytes(parts: dict, name: str) -> bytes:
    import build123d as bd

    children = []
    for label, shape in parts.items():
        s = shape.moved(bd.Location())
        s.label = label
        children.append(s)
    assembly = bd.Compound(children=children, label=name)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "assembly.step"
        if not bd.export_step(assembly, str(path)):
            raise WriteError("build123d could not write the STEP assembly")
        return path.read_bytes()


def export_parts(
    parts: dict,
    out_dir,
    tolerance: float = 0.01,
    formats=FORMATS,
    name: str = "finger",
    design: dict | None = None,
    protect=(),
    turns: dict | None = None,
) -> dict:
    """Mesh, check and write every part; return the manifest (also written as JSON).

    Parameters
    ----------
    parts : dict of name -> build123d Part, mm, in design coordinates
    out_dir : directory to write into (created if missing)
    tolerance : float, mm
        Absolute chord error of the meshes (0.0001 to 1 mm).
    formats : subset of ("stl", "3mf", "step")
    name : file name stem
    design : the design's parameters, copied into the manifest
    protect : inputs (paths, or path -> what it is) that no output may overwrite
    turns : part name -> (degrees about x, y, z): how each part is turned to print
        (a built finger's ``print_turns``); the rest print as they are. Each is then
        laid on the bed on its lowest face.

    Returns
    -------
    dict
        The manifest: per part its files (with SHA-256), volumes, box, chord error.

    Notes
    -----
    Every mesh is checked before anything is written; a defective part raises
    MeshDefect and no file is written. The set is written all or nothing
    (:func:`write_set`): the manifest, last, vouches for a complete set.

    Examples
    --------
    >>> import build123d as bd, pathlib, tempfile, export
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> man = export.export_parts({"plate": bd.Box(10, 10, 2)}, out, formats=("stl",),
    ...                           name="demo")
    >>> sorted(p.name for p in out.iterdir())
    ['demo.manifest.json', 'demo_plate.stl']
    >>> man["parts"]["plate"]["mesh_volume_mm3"], man["parts"]["plate"]["triangles"]
    (200.0, 12)
    """
    tol, fmts, out = check_options(tolerance, formats, out_dir)
    for f in _file_names(parts, fmts, name):  # before any work: names and inputs
        check_not_input(_inside(out, f), protect)
    if not parts:
        raise ExportParameterError("parts is empty: nothing to export")
    turns = dict(turns or {})
    unknown = sorted(set(turns) - set(parts))
    if unknown:
        raise ExportParameterError(f"turns names {unknown[0]!r}, which is not among the parts")
    for part, t in turns.items():
        ok = isinstance(t, (tuple, list)) and len(t) == 3
        if not ok or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in t):
            raise ExportParameterError(f"turns[{part!r}]={t!r} must be 3 finite angles in deg")
    placed = _layout(parts, turns)
    meshes, records = {}, {}
    for part, shape in placed.items():
        meshes[part] = mesh = to_trimesh(shape, tol, part)
        lo, hi = mesh.bounds
        records[part] = {
            "turn_deg": [float(v) for v in turns.get(part, (0.0, 0.0, 0.0))],
            "cad_volume_mm3": float(shape.volume),
            "mesh_volume_mm3": float(mesh.volume),
            "bounding_box_mm": [lo.tolist(), hi.tolist()],
            "triangles": len(mesh.faces),
            "chord_error_mm": mesh.metadata["chord_error_mm"],
            "files": {},
        }
    blobs = {}
    if "stl" in fmts:
        for part, mesh in meshes.items():
            blobs[(part, "stl")] = (f"{name}_{part}.stl", to_stl_bytes(mesh, part))
    if "3mf" in fmts:
        blobs[(None, "3mf")] = (f"{name}.3mf", to_3mf_bytes(meshes))
    if "step" in fmts:
        blobs[(None, "step")] = (f"{name}.step", _step_bytes(parts, name))
    manifest = {
        "name": name,
        "tolerance_mm": tol,
        "units": "mm",
        "orientation": "STL/3MF: each part turned by its turn_deg, its lowest face on the bed "
        "at z = 0, parts side by side; "
        "STEP: the assembly in design coordinates",
        "design": design or {},
        "versions": _versions(),
        "parts": records,
        "files": {},
    }
    for (part, fmt), (fname, data) in blobs.items():
        entry = {"file": fname, "sha256": sha256(data), "bytes": len(data)}
        if part is None:
            manifest["files"][fmt] = entry
        else:
            records[part]["files"][fmt] = entry
    files = {fname: data for fname, data in blobs.values()}
    files[f"{name}.manifest.json"] = (json.dumps(manifest, indent=2) + "\n").encode()
    write_set(out, files, f"{name}.manifest.json", protect)
    return manifest


def _file_names(parts, fmts, name: str) -> list[str]:
    names = [f"{name}_{part}.stl" for part in parts] if "stl" in fmts else []
    names += [f"{name}.{fmt}" for fmt in fmts if fmt != "stl"]
    return [*names, f"{name}.manifest.json"]


def _inside(out: Path, fname: str) -> Path:
    """``out / fname``, refused unless it is a plain name that stays inside ``out``."""
    target = out / fname
    if (
        Path(fname).name != fname
        or fname in ("", ".", "..")
        or not (target.resolve().parent == out.resolve())
    ):
        raise ExportParameterError(
            f"file name {fname!r} would be written outside {str(out)!r}: names must be plain"
        )
    return target


def write_set(out, files: dict[str, bytes], commit: str, protect=()) -> None:
    """Write a set of files into ``out`` so that it is the old set or the new one.

    Everything is written into a staging directory inside ``out`` first (same file
    system, so the moves are renames). Then the old ``commit`` file (the manifest that
    vouches for a set) is removed, every file is moved into place, and ``commit`` last:
    a set with its manifest is always complete, and one without a manifest is an
    interrupted run, redone by the next. Leftovers of an interrupted run (staging
    directories, temporary files) are removed first.

    Parameters
    ----------
    out : path-like
        The directory (made if missing).
    files : dict of str to bytes
        Plain file names to their contents.
    commit : str
        The file that vouches for the set (one of ``files``), written last.
    protect : mapping or sequence of paths
        Inputs that no file may overwrite (:func:`check_not_input`).

    Examples
    --------
    >>> import pathlib, tempfile, export
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "set"
    >>> export.write_set(out, {"part.stl": b"solid", "manifest.json": b"{}"}, "manifest.json")
    >>> sorted(p.name for p in out.iterdir())
    ['manifest.json', 'part.stl']
    """
    import shutil

    out = Path(out)
    targets = {f: _inside(out, f) for f in files}
    for t in targets.values():
        check_not_input(t, protect)
    try:
        out.mkdir(parents=True, exist_ok=True)
        _clean_leftovers(out, files)
        stage = Path(tempfile.mkdtemp(prefix=f".{commit}.", suffix=STAGING, dir=out))
    except OSError as err:
        raise WriteError(f"cannot write into {str(out)!r}: {err.strerror or err}") from err
    try:
        for fname, data in files.items():
            atomic_write(stage / fname, data)
        try:
            targets[commit].unlink(missing_ok=True)
            for fname in files:
                if fname != commit:
                    os.replace(stage / fname, targets[fname])
            os.replace(stage / commit, targets[commit])
        except OSError as err:
            raise WriteError(f"cannot write into {str(out)!r}: {err.strerror or err}") from err
    finally:
        shutil.rmtree(stage, ignore_errors=True)


STAGING = ".staging"


def _clean_leftovers(out: Path, files) -> None:
    """Remove what an interrupted write of these files left.

    Staging directories and the temporary ``.NAME.xxxx.part`` files of
    :func:`atomic_write`.
    """
    import shutil

    for p in out.iterdir():
        n = p.name
        if n.startswith(".") and n.endswith(STAGING) and p.is_dir():
            if any(n.startswith(f".{f}.") for f in files):
                shutil.rmtree(p, ignore_errors=True)
        elif (
            n.startswith(".") and n.endswith(".part") and any(n.startswith(f".{f}.") for f in files)
        ):
            p.unlink(missing_ok=True)
