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
file, then renamed); one that cannot be read, or holds anything but what it should (the
arrays checked: shapes, types, finite values), is a miss and is written again.

Its size is capped: ``$FINGERDESIGN_CACHE_MB`` megabytes (default :data:`LIMIT_MB`).
Entries are small (kilobytes a section, tens for a view mesh), but every change of the
code or of a library's version keys them afresh and a design search cuts thousands:
once a write takes the directory over the cap (as this process counts it: measured
again when its count reaches the cap, or every 200 writes), the entries read or written
longest ago go (a read marks its entry used; never the entry just written) until it
holds three quarters of the cap, with any temporary file a killed writer left behind an
hour before (only the cache's own files,
named by their hash: a directory shared with other files keeps those). An entry
another process removes under a reader is a miss, as any missing entry is.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import re
import stat
import tempfile
import time
import warnings
from enum import Enum
from functools import cache
from pathlib import Path

import numpy as np

from ._errors import FingerDesignError

__all__ = [
    "CacheWarning",
    "cache_dir",
    "key",
    "load",
    "mesh_arrays",
    "profile_arrays",
    "store",
]

FORMAT = "fingerdesign-cache 1"  #: changes when an entry's layout changes
#: MB: the cache's size cap where ``$FINGERDESIGN_CACHE_MB`` does not set one
LIMIT_MB = 256.0
_STALE_S = 3600.0  #: s: a temporary file this old is a killed writer's
_ENTRY = re.compile(r"[0-9a-f]{64}")  #: an entry's name (a hash); nothing else is evicted
_OFF = {"off", "0", "no", "false", "none"}
_LIBRARIES = ("build123d", "cadquery-ocp-novtk", "numpy", "trimesh")


class CacheSettingError(FingerDesignError, ValueError):
    """A cache setting that means nothing (the message names it, its value and unit)."""


class CacheWarning(UserWarning):
    """The section cache cannot be written: the work goes on without it.

    Said once per directory and process; the command line prints it as one line.
    """


_UNWRITABLE: set[str] = set()  #: the directories already said to be unwritable


def _unwritable(where: Path, err: OSError) -> None:
    if str(where) in _UNWRITABLE:
        return
    _UNWRITABLE.add(str(where))
    named = (
        f"FINGERDESIGN_CACHE={str(where)!r}"
        if "FINGERDESIGN_CACHE" in os.environ
        else f"the section cache {str(where)!r}"
    )
    warnings.warn(
        CacheWarning(
            f"{named} cannot be written ({err.strerror or err}): every run cuts the "
            "finger's sections again; give a directory that can be written, or "
            "FINGERDESIGN_CACHE=off"
        ),
        stacklevel=3,
    )


def limit_bytes() -> float:
    """The cache's size cap, bytes (``$FINGERDESIGN_CACHE_MB``, else :data:`LIMIT_MB`)."""
    text = os.environ.get("FINGERDESIGN_CACHE_MB")
    if text is None or not text.strip():
        return LIMIT_MB * 1e6
    try:
        mb = float(text)
    except ValueError:
        mb = math.nan
    if not (mb > 0 and math.isfinite(mb)):
        raise CacheSettingError(
            f"FINGERDESIGN_CACHE_MB={text!r}: the section cache's cap must be a finite "
            "number of megabytes > 0 (FINGERDESIGN_CACHE=off turns the cache off)"
        )
    return mb * 1e6


def cache_dir() -> Path | None:
    """The cache's directory, or None where it is turned off (``FINGERDESIGN_CACHE=off``)."""
    where = os.environ.get("FINGERDESIGN_CACHE")
    if where is not None:
        where = where.strip()  # (" /tmp/c" pasted with its space was a folder " " here)
        return None if where.lower() in _OFF or not where else Path(where)
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except RuntimeError:  # no home (no $HOME, no passwd entry): no cache
            return None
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


def _plain(v):
    """A design's value as JSON has it.

    Each dataclass a table of all its fields: a groove's options a list of their own,
    never merged into its fields (an option could carry a field's name).
    """
    if dataclasses.is_dataclass(v):
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, Enum):
        return v.value
    if v is None or isinstance(v, bool | int | float | str):
        return v
    raise TypeError(f"{type(v).__name__} in a design")  # pragma: no cover - all are plain


def key(design, what: str, **params) -> str | None:
    """The entry's name for ``what`` of ``design``'s geometry and ``params``.

    None if nothing is cached (the cache is off, or a shape comes from outside the
    package).
    """
    if cache_dir() is None or not _ours(design):
        return None
    limit_bytes()  # (a bad cap said at once, before anything is cut)
    parts = ("finger", "groove", "insert", "bumps", "membrane")
    geometry = {k: _plain(getattr(design, k)) for k in parts}
    text = json.dumps([what, geometry, params], sort_keys=True)
    return hashlib.sha256((_code() + text).encode()).hexdigest()


def load(name: str | None) -> dict | None:
    """The arrays of the entry ``name``, or None (no cache, no entry, or unreadable).

    Whether they are what the entry should hold is the caller's to check (a miss if not).
    """
    where = cache_dir()
    if name is None or where is None:
        return None
    path = where / f"{name}.npz"
    try:
        if not stat.S_ISREG(path.stat().st_mode):  # (a FIFO would block the read)
            return None
        with open(path, "rb") as f, np.load(f, allow_pickle=False) as data:
            kept = {k: data[k] for k in data.files}
        with contextlib.suppress(OSError):  # used now: the last to go (a read-only cache
            os.utime(path)  # is read all the same)
        return kept
    except FileNotFoundError:
        return None
    except Exception:  # damaged (a disk filled up, a file truncated): written again
        return None


def profile_arrays(kept: dict | None) -> bool:
    """Whether ``kept`` holds a profile: x and z, 1-D finite reals of one length, x rising."""
    if kept is None or set(kept) != {"x", "z"}:
        return False
    x, z = kept["x"], kept["z"]
    return (
        x.dtype.kind == z.dtype.kind == "f"
        and x.ndim == z.ndim == 1
        and x.size == z.size >= 2
        and bool(np.isfinite(x).all() and np.isfinite(z).all())
        and bool((np.diff(x) >= 0).all())
    )


def mesh_arrays(kept: dict | None, names) -> bool:
    """Whether ``kept`` holds a mesh per name.

    ``NAME.v`` finite (n, 3) reals, ``NAME.f`` (m, 3) whole numbers indexing them.
    """
    if kept is None or set(kept) != {f"{n}.{a}" for n in names for a in ("v", "f")}:
        return False
    for n in names:
        v, f = kept[f"{n}.v"], kept[f"{n}.f"]
        if not (v.dtype.kind == "f" and v.ndim == 2 and v.shape[1] == 3 and v.shape[0] > 0):
            return False
        if not (f.dtype.kind in "iu" and f.ndim == 2 and f.shape[1] == 3 and f.shape[0] > 0):
            return False
        if not (np.isfinite(v).all() and f.min() >= 0 and f.max() < v.shape[0]):
            return False
    return True


def store(name: str | None, **arrays) -> None:
    """Keep ``arrays`` as the entry ``name``; a cache that cannot be written is no cache.

    A :class:`CacheWarning` says so, once. Written whole: to a file of its own (made
    exclusively: never one planted there), then renamed; an interrupted write leaves
    nothing behind.
    """
    where = cache_dir()
    if name is None or where is None:
        return
    limit = limit_bytes()
    tmp = None
    try:
        where.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=where, prefix=f"{name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        path = where / f"{name}.npz"
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        _unwritable(where, err)
        return
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    with contextlib.suppress(OSError):  # (written: an eviction that fails waits for the next)
        _after_write(where, path, limit)


#: per directory: this process's estimate of its size (bytes) and its writes since it
#: was last measured; the directory is measured again when the estimate reaches the cap
#: or after :data:`_RESCAN` writes (other processes write to it too)
_SIZE: dict[str, list] = {}
_RESCAN = 200


def _after_write(where: Path, path: Path, limit: float) -> None:
    """Count the entry just written; measure and evict when the cap may be reached.

    (Measuring is a scan of the directory: 30 ms at 5000 entries, so not at every
    write.)
    """
    seen = _SIZE.get(str(where))
    if seen is not None:
        with contextlib.suppress(OSError):
            seen[0] += path.stat().st_size
        seen[1] += 1
        if seen[0] <= limit and seen[1] < _RESCAN:
            return
    _SIZE[str(where)] = [_evict(where, limit, keep=path), 0]


def _evict(where: Path, limit: float, keep: Path | None = None) -> float:
    """The cache down to three quarters of ``limit`` (bytes) once over it: its size after.

    The least recently used entries first (never ``keep``, the entry just written: a
    cap below one design's entries keeps the last); and the temporary files killed
    writers left.
    """
    now = time.time()
    entries = []
    for e in os.scandir(where):
        try:
            st = e.stat(follow_symlinks=False)
        except OSError:  # (gone meanwhile: another process's eviction)
            continue
        if not stat.S_ISREG(st.st_mode):
            continue
        stem = e.name.split(".", 1)[0]
        if not _ENTRY.fullmatch(stem):  # not the cache's: never touched
            continue
        if e.name.endswith(".tmp"):
            if now - st.st_mtime > _STALE_S:
                with contextlib.suppress(OSError):
                    os.unlink(e.path)
        elif e.name == f"{stem}.npz":
            entries.append((st.st_mtime, st.st_size, e.path))
    total = sum(size for _, size, _ in entries)
    if total <= limit:
        return total
    for _, size, path in sorted(entries):
        if total <= 0.75 * limit:
            break
        if keep is not None and path == str(keep):
            continue
        with contextlib.suppress(OSError):
            os.unlink(path)
        total -= size
    return total
