"""Input files as every reader here takes them: regular files, of a bounded size, as text.

One policy for every file a command reads (design files, plate specs, rig files, DAQ
layouts, search files, recordings, surfaces): a path that is not a regular file (a
directory, a FIFO, a device, a socket, a symbolic link that loops) is refused naming what
it is, before anything opens it (a FIFO with no writer would block the reader for ever,
``/dev/zero`` would fill the memory); a file larger than its kind's limit is refused from
its size; text must be UTF-8 without NUL bytes; TOML that does not parse, or nests deeper
than a parser should follow, is refused naming the file. Every refusal is the caller's
error class, one line.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import tomllib
from pathlib import Path

from ._errors import RigError

__all__ = ["MAX_TEXT_BYTES", "check_input", "kind_of", "read_text", "read_toml"]

MAX_TEXT_BYTES = 16 << 20  #: a text input's largest size: 16 MiB (a design file is ~1 kB)
MAX_NESTING = 64  #: arrays and inline tables within each other, in a TOML file


def kind_of(path) -> str:
    """What is at ``path``, in words ("a regular file", "a FIFO", ..., "nothing").

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    str
        "a regular file", "a directory", "a FIFO (a named pipe)", "a character device",
        "a block device", "a socket", "a symbolic link that loops", "nothing (it does
        not exist)", "unreadable (...)" or "not a regular file".

    Examples
    --------
    >>> import rig
    >>> rig.kind_of("/dev/null"), rig.kind_of("/no/such/file")
    ('a character device', 'nothing (it does not exist)')
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "nothing (it does not exist)"
    except RuntimeError:  # (a loop of symbolic links, as some calls report it)
        return "a symbolic link that loops"
    except OSError as err:
        if err.errno == 40:  # ELOOP
            return "a symbolic link that loops"
        return f"unreadable ({err.strerror})"
    for test, name in (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (a named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def check_input(path, what: str, error=ValueError, limit: int | None = None) -> int:
    """Refuse ``path`` unless it is a regular file of at most ``limit`` bytes; its size.

    Parameters
    ----------
    path : str or path-like
    what : str
        Names the file in the message ("design file", "--surface").
    error : type of Exception
        The error raised on a refusal.
    limit : int, bytes, optional
        The largest size allowed; None: any.

    Returns
    -------
    int, bytes
        The file's size.

    Examples
    --------
    >>> import rig
    >>> rig.check_input("/dev/zero", "design file")
    Traceback (most recent call last):
    ...
    ValueError: design file '/dev/zero' is a character device, not a regular file
    """
    kind = kind_of(path)
    if kind.startswith("nothing"):
        raise error(f"{what} {str(path)!r} does not exist")
    if kind != "a regular file":
        raise error(f"{what} {str(path)!r} is {kind}, not a regular file")
    size = os.stat(path).st_size
    if limit is not None and size > limit:
        raise error(
            f"{what} {str(path)!r} is {size / 2**20:.1f} MiB, more than such a file may be "
            f"({limit / 2**20:g} MiB)"
        )
    return size


def read_text(path, what: str, error=ValueError, limit: int = MAX_TEXT_BYTES) -> str:
    r"""The text of an input file: a regular file, at most ``limit`` bytes, UTF-8, no NUL.

    Parameters
    ----------
    path : str or path-like
    what : str
        Names the file in the message ("design file", "insert.profile").
    error : type of Exception
        The error raised on a refusal.
    limit : int, bytes
        The largest size allowed.

    Returns
    -------
    str

    Examples
    --------
    >>> import pathlib, tempfile, rig
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "rig.toml"
    >>> _ = path.write_bytes(b"[rig] # caf\xe9\n")
    >>> rig.read_text(path, "rig file")
    Traceback (most recent call last):
    ...
    ValueError: rig file '...rig.toml' is not UTF-8 text (byte 0xe9 at offset 11): save it as UTF-8
    """
    check_input(path, what, error, limit)
    p = Path(path)
    try:
        with p.open("rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as err:
        raise error(f"{what} {str(p)!r} cannot be read: {err.strerror}") from err
    if len(raw) > limit:  # it grew meanwhile
        raise error(f"{what} {str(p)!r} is more than {limit / 2**20:g} MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(
            f"{what} {str(p)!r} is not UTF-8 text (byte 0x{raw[err.start]:02x} at offset "
            f"{err.start}): save it as UTF-8"
        ) from err
    if "\x00" in text:
        raise error(f"{what} {str(p)!r} is not text (it holds NUL bytes)")
    return text


def read_toml(path, what: str, error=ValueError) -> tuple[dict, str]:
    r"""The TOML table and the text of an input file (:func:`read_text`, then parsed).

    Parameters
    ----------
    path : str or path-like
    what : str
        Names the file in the message ("rig file", "design file").
    error : type of Exception
        The error raised on a refusal.

    Returns
    -------
    table : dict
        The parsed TOML.
    text : str
        The file's text.

    Examples
    --------
    >>> import pathlib, tempfile, rig
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "deep.toml"
    >>> _ = path.write_text("a = " + "[" * 500 + "]" * 500 + "\n")
    >>> rig.read_toml(path, "rig file")
    Traceback (most recent call last):
    ...
    ValueError: rig file '...deep.toml' nests arrays or tables more than 64 deep
    """
    text = read_text(path, what, error)
    if _nesting(text) > MAX_NESTING:
        raise error(f"{what} {str(path)!r} nests arrays or tables more than {MAX_NESTING} deep")
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as err:
        raise error(f"{what} {str(path)!r} is not valid TOML: {err}") from err
    except RecursionError as err:  # (deeper than the count above saw: strings aside)
        raise error(f"{what} {str(path)!r} nests arrays or tables too deep") from err
    except ValueError as err:  # (Python's: an integer of more than 4300 digits)
        raise error(f"{what} {str(path)!r} cannot be read: {unreadable(err)}") from err


def unreadable(err: ValueError) -> str:
    """What a parser's ValueError says of a file, shortly (one line, no Python advice).

    JSON's and TOML's own errors as they are; a text not UTF-8; an integer longer than
    Python converts (4300 digits: ``int()`` refuses it, and the parsers with it).
    """
    if isinstance(err, UnicodeDecodeError):
        return "not UTF-8 text"
    text = str(err)
    if "digits" in text and "integer string conversion" in text:
        return "it holds an integer of more than 4300 digits"
    return text.splitlines()[0] if text else type(err).__name__


def _nesting(text: str) -> int:
    """The deepest run of open brackets and braces (an upper bound of TOML's nesting).

    Brackets inside strings and comments count too: a bound, cheap and never too low.
    """
    depth = best = 0
    for c in text:
        if c in "[{":
            depth += 1
            best = max(best, depth)
        elif c in "]}":
            depth = max(0, depth - 1)
    return best


def atomic_write(path, data: bytes, before=None) -> Path:
    """Write ``data`` to ``path`` all or nothing: a file of its own beside it, then renamed.

    The temporary file's name is its own (two writers of one directory do not meet on
    it), it is gone whatever happens, and a file replaced keeps its permissions (a new
    one gets the umask's). ``before(tmp)``: called on the written temporary file before
    it takes the name (what raises there leaves the old file as it was). A symbolic link
    is written through: its target gets the data, the link stays. A path that is not a
    regular file (a device, a FIFO) is refused (a :class:`RigError`).

    Parameters
    ----------
    path : path-like
        Its directory exists.
    data : bytes
    before : callable, optional

    Returns
    -------
    Path
        The file written (``path``, or the file it links to).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from rig._files import atomic_write
    >>> atomic_write(pathlib.Path(tempfile.mkdtemp()) / "a.txt", b"hi").read_bytes()
    b'hi'
    """
    p = Path(os.path.realpath(path))
    if p.exists() and not p.is_file():  # a device or a FIFO replaced by a file is gone
        raise RigError(f"will not write {str(p)!r}: it is {kind_of(p)}, not a regular file")
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        if p.exists():
            os.chmod(tmp, stat.S_IMODE(p.stat().st_mode))
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        if before is not None:
            before(Path(tmp))
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return p
