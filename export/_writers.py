"""Encoders (pure: mesh -> bytes) and one atomic writer (temporary file, then rename)."""

from __future__ import annotations

import contextlib
import hashlib
import os
import stat
import tempfile
from pathlib import Path

import numpy as np

from ._errors import WriteError

__all__ = [
    "atomic_write",
    "check_not_input",
    "guarding",
    "sha256",
    "to_3mf_bytes",
    "to_stl_bytes",
]

#: inputs no atomic write may replace, whoever writes (:func:`guarding`): path -> label
_GUARDED: dict[Path, str] = {}


def to_stl_bytes(mesh, name: str = "part") -> bytes:
    """Binary STL of a trimesh mesh (mm).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    name : str
        Written into the header.

    Returns
    -------
    bytes

    Examples
    --------
    >>> import trimesh, export
    >>> len(export.to_stl_bytes(trimesh.creation.box((1, 1, 1)), "cube"))  # 84 + 12 x 50
    684
    """
    import trimesh

    return trimesh.exchange.stl.export_stl(mesh)


def to_3mf_bytes(meshes: dict) -> bytes:
    """A 3MF package (mm) holding every mesh as its own object and build item.

    Parameters
    ----------
    meshes : dict of str to trimesh.Trimesh
        Name to mesh, mm.

    Returns
    -------
    bytes
        The package (a zip).

    Examples
    --------
    >>> import trimesh, export
    >>> data = export.to_3mf_bytes({"cube": trimesh.creation.box((1, 1, 1))})
    >>> data[:2]
    b'PK'
    """
    import lib3mf

    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.SetUnit(lib3mf.ModelUnit.MilliMeter)
    for name, mesh in meshes.items():
        obj = model.AddMeshObject()
        obj.SetName(name)
        v = np.asarray(mesh.vertices, dtype=float)
        f = np.asarray(mesh.faces, dtype=np.int64)
        positions = [lib3mf.Position((float(a), float(b), float(c))) for a, b, c in v]
        triangles = [lib3mf.Triangle((int(a), int(b), int(c))) for a, b, c in f]
        obj.SetGeometry(positions, triangles)
        model.AddBuildItem(obj, wrapper.GetIdentityTransform())
    writer = model.QueryWriter("3mf")
    return bytes(writer.WriteToBuffer())


#: what a path that is not a regular file is, in words
_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (a named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _mode_to_keep(p: Path) -> int | None:
    """The mode of the file ``p`` replaces (None: there is none).

    Refuses a read-only file, and anything that is not a regular file (a device or a FIFO
    replaced by a file would be gone: ``--out /dev/null`` as root replaced the device).
    """
    try:
        st = p.stat()
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):  # a device, a FIFO, a socket: replaced, it is lost
        kind = next((name for test, name in _KINDS if test(st.st_mode)), "not a regular file")
        raise WriteError(
            f"will not write {str(p)!r}: it is {kind}, not a regular file; choose a file's name"
        )
    mode = st.st_mode & 0o7777
    if not os.access(p, os.W_OK) or not mode & 0o222:
        raise WriteError(
            f"will not write {str(p)!r}: it is read-only (mode {mode:04o}); make it "
            "writable or choose another output"
        )
    return mode


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def check_not_input(path, protect=()) -> None:
    """Refuse to write ``path`` if it is (or resolves to) one of the inputs ``protect``.

    Parameters
    ----------
    path : path-like
    protect : mapping of path to str, or sequence of paths
        The inputs, with what each is (for the message).

    Raises
    ------
    WriteError
        Naming the path and what it is.

    Examples
    --------
    >>> import export
    >>> export.check_not_input("out/finger.stl", {"finger.toml": "the design"})
    >>> export.check_not_input("finger.toml", {"finger.toml": "the design"})
    Traceback (most recent call last):
    ...
    export._errors.WriteError: will not write 'finger.toml': it is the design, ...
    """
    p = Path(path)
    what = protect if isinstance(protect, dict) else {q: "an input" for q in protect}
    what = {**_GUARDED, **what}
    for q, label in what.items():
        q = Path(q)
        same = p.resolve() == q.resolve()
        if not same and p.exists() and q.exists():
            try:
                same = os.path.samefile(p, q)
            except OSError:
                same = False
        if same:
            raise WriteError(
                f"will not write {str(p)!r}: it is {label}, which writing would destroy; "
                "choose another output"
            )


@contextlib.contextmanager
def guarding(inputs):
    """Within the block, no :func:`atomic_write` replaces one of ``inputs``.

    ``inputs``: a mapping of path to what it is (for the message), e.g. every input a
    command was given: the guard holds for every file it writes, wherever its name
    comes from (a directory output's files included).

    Parameters
    ----------
    inputs : mapping of path to str
        Each input, with what it is.

    Examples
    --------
    >>> import pathlib, tempfile, export
    >>> design = pathlib.Path(tempfile.mkdtemp()) / "finger.toml"
    >>> with export.guarding({design: "the design file"}):
    ...     export.atomic_write(design, b"")
    Traceback (most recent call last):
    ...
    export._errors.WriteError: will not write '...finger.toml': it is the design file, ...
    """
    added = {Path(q): label for q, label in dict(inputs).items() if Path(q) not in _GUARDED}
    _GUARDED.update(added)
    try:
        yield
    finally:
        for q in added:
            _GUARDED.pop(q, None)


def atomic_write(path, data: bytes, protect=()) -> Path:
    """Write ``data`` to ``path`` all or nothing: a temporary file beside it, then rename.

    A file replaced keeps its mode; a read-only one is refused (a WriteError), as is a
    file that is an input (``protect``, :func:`guarding`).

    Parameters
    ----------
    path : path-like
    data : bytes
    protect : mapping or sequence of paths
        Inputs that must not be written over (:func:`check_not_input`).

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import pathlib, tempfile, export
    >>> p = export.atomic_write(pathlib.Path(tempfile.mkdtemp()) / "a.txt", b"hi")
    >>> p.read_bytes()
    b'hi'
    """
    p = Path(path)
    check_not_input(p, protect)
    mode = _mode_to_keep(p)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".part", dir=p.parent)
    except OSError as err:
        raise WriteError(f"cannot write {str(p)!r}: {err.strerror or err}") from err
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if mode is None:  # mkstemp makes 0600; a new print file is an ordinary file
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, p)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise WriteError(f"cannot write {str(p)!r}: {err.strerror or err}") from err
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p
