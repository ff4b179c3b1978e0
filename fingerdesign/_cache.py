"""The section cache: a design's CAD sections and view meshes, kept on disk by content.

Building a finger costs little; loading build123d and OCCT to build it costs two to
three seconds in every new process. A finger from :func:`fingerdesign.cached_build` is
built only when something needs its solids (an export); its sections and the report's
view meshes are read from this cache where the same geometry (the design's body,
groove, insert, bumps and membrane) was cut before by the same code, and written to it
where not. :func:`fingerdesign.build` stays pure: it builds at once and caches nothing.

Where: ``$FINGERDESIGN_CACHE``, else ``$XDG_CACHE_HOME/fingerdesign``, else
``~/.cache/fingerdesign``; ``FINGERDESIGN_CACHE=off`` turns it off. An entry's name is
a hash of what it depends on: the geometry, the section's y and tolerance, the source of
the fingerdesign and export packages, and the versions of the libraries that cut and
mesh (build123d, OCP, numpy, trimesh). A design whose groove or bump shape comes from
outside the package (a shape registered by a script) is never cached: its code is not
in the hash. Entries are ``.npz`` files (no pickle), each written whole (to a temporary
file, then renamed); one that cannot be read is a miss and is written again. Nothing is
evicted: the entries are small (kilobytes a section); delete the directory to empty it.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from functools import cache
from pathlib import Path

import numpy as np

__all__ = ["cache_dir", "key", "load", "store"]

FORMAT = "fingerdesign-cache 1"  #: changes when an entry's layout changes
_OFF = {"off", "0", "no", "false", "none"}
_LIBRARIES = ("build123d", "cadquery-ocp-novtk", "numpy", "trimesh")


def cache_dir() -> Path | None:
    """The cache's directory, or None where it is turned off (``FINGERDESIGN_CACHE=off``)."""
    where = os.environ.get("FINGERDESIGN_CACHE")
    if where is not None:
        return None if where.strip().lower() in _OFF or not where.strip() else Path(where)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fingerdesign"


@cache
def _code() -> str:
    """A hash of the code behind an entry.

    This package's and export's source, and the versions of the libraries that cut and
    mesh.
    """
    from importlib import metadata, util

    meshes = Path(util.find_spec("export").origin).parent  # (found, not imported: trimesh)
    h = hashlib.sha256(FORMAT.encode() + source_hash([Path(__file__).parent, meshes]).encode())
    for lib in _LIBRARIES:
        try:
            h.update(f"{lib}={metadata.version(lib)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{lib}=?".encode())
    return h.hexdigest()


def source_hash(roots) -> str:
    """A hash of every ``.py`` file under ``roots`` (their paths and bytes)."""
    h = hashlib.sha256()
    for root in roots:
        for path in sorted(Path(root).rglob("*.py")):
            h.update(str(path.relative_to(Path(root).parent)).encode() + b"\0")
            h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def _ours(design) -> bool:
    """Whether every shape the design's CAD uses is this package's own (its code hashed)."""
    kinds = [design.groove.kind] if design.groove is not None else []
    kinds += [b.form for b in design.bumps]
    return all(type(k).__module__.startswith("fingerdesign.") for k in kinds)


def key(design, what: str, **params) -> str | None:
    """The entry's name for ``what`` of ``design``'s geometry and ``params``.

    None if the design may not be cached (a shape from outside the package).
    """
    from ._design import design_table

    if not _ours(design):
        return None
    table = design_table(design)
    geometry = {k: table[k] for k in ("finger", "groove", "insert", "bumps", "membrane")}
    text = json.dumps([what, geometry, params], sort_keys=True, default=repr)
    return hashlib.sha256((_code() + text).encode()).hexdigest()


def load(name: str | None) -> dict | None:
    """The arrays of the entry ``name``, or None (no cache, no entry, or unreadable)."""
    where = cache_dir()
    if name is None or where is None:
        return None
    path = where / f"{name}.npz"
    try:
        with open(path, "rb") as f, np.load(f, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except FileNotFoundError:
        return None
    except Exception:  # damaged (a disk filled up, a file truncated): written again
        return None


def store(name: str | None, **arrays) -> None:
    """Keep ``arrays`` as the entry ``name``; a cache that cannot be written is no cache."""
    where = cache_dir()
    if name is None or where is None:
        return
    tmp = where / f"{name}.{os.getpid()}.{threading.get_ident()}.tmp"
    try:
        where.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, where / f"{name}.npz")
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
