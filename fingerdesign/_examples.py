"""The files the package carries besides its code.

Example designs, plate and search specs, a rig file and a DAQ layout, the design file's
schema and the sensor's sketch, found through the installed package wherever it runs.
"""

from __future__ import annotations

import os
import re
from importlib import resources
from pathlib import Path

from ._errors import DesignError

__all__ = ["copy_examples", "example", "examples", "examples_folder", "schema", "sketch"]


def examples_folder() -> Path:
    """Where the installed examples are.

    Returns
    -------
    Path
        The package's ``examples`` directory.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> (fd.examples_folder() / "groove5.toml").is_file()
    True
    """
    return Path(str(resources.files("fingerdesign") / "examples"))


def examples() -> dict[str, str]:
    """The installed examples: file name to what it is (its comment's first sentence).

    Returns
    -------
    dict of str to str
        Each example's file name (its ``.toml`` files) to what it is.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.examples()["groove5.toml"]
    "The SI's first finger: a 5 mm wide groove (Figure 4b; ghosts for 1.5 mm dots)."
    """
    out = {}
    for p in sorted(examples_folder().glob("*.toml")):
        words = []  # the comment's lines of prose, up to its first command or key
        for line in p.read_text(encoding="utf-8").splitlines():
            if not line.startswith("# "):
                break
            words.append(line[2:].strip())
        text = re.split(r"(?<=[.?!])\s", " ".join(words), maxsplit=1)[0]
        out[p.name] = text
    return out


def example(name: str) -> Path:
    """The path of the installed example ``name`` (e.g. ``"groove5.toml"``).

    Parameters
    ----------
    name : str
        A file name, no directory.

    Returns
    -------
    Path

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.load_design(fd.example("groove5.toml")).groove.width
    5.0
    """
    p = examples_folder() / str(name)
    if Path(str(name)).name != str(name) or not p.is_file():
        raise DesignError(
            f"example {name!r} is not one of the installed examples: "
            f"{', '.join(examples())} (fingerdesign examples lists them)"
        )
    return p


def schema() -> Path:
    """The design file's schema (every key, its default and its unit), as installed.

    Returns
    -------
    Path
        Its ``schema.md``.

    Examples
    --------
    >>> import fingerdesign as fd
    >>> fd.schema().name, "groove.width" in fd.schema().read_text(encoding="utf-8")
    ('schema.md', True)
    """
    return Path(str(resources.files("fingerdesign") / "schema.md"))


def sketch() -> Path:
    """The sensor board's Arduino sketch, as installed.

    Returns
    -------
    Path
        Its directory (``fingersensor.ino``, ``Makefile``).

    Examples
    --------
    >>> import fingerdesign as fd
    >>> (fd.sketch() / "fingersensor.ino").is_file()
    True
    """
    return Path(str(resources.files("rig") / "firmware" / "fingersensor"))


def copy_examples(to) -> list[Path]:
    """Copy the examples, the schema and the sketch into ``to``; never over a file.

    Refused, before anything is copied, if a file of the same name is there and differs.

    Parameters
    ----------
    to : path-like
        The directory (made where missing).

    Returns
    -------
    list of Path
        The files copied (those there already, the same, are left).

    Examples
    --------
    >>> import pathlib, tempfile, fingerdesign as fd
    >>> to = pathlib.Path(tempfile.mkdtemp())
    >>> done = fd.copy_examples(to)
    >>> (to / "groove5.toml").is_file(), fd.copy_examples(to)  # again: nothing new
    (True, [])
    """
    to = Path(to)
    pairs = [(p, to / p.name) for p in sorted(examples_folder().glob("*.toml"))]
    pairs.append((schema(), to / "schema.md"))
    pairs += [(p, to / "fingersensor" / p.name) for p in sorted(sketch().iterdir()) if p.is_file()]
    clash = [str(d) for s, d in pairs if os.path.lexists(d) and not d.is_file()]
    clash += [str(p) for p in {d.parent for _, d in pairs} if p.exists() and not p.is_dir()]
    clash += [str(d) for s, d in pairs if d.is_file() and d.read_bytes() != s.read_bytes()]
    if clash:
        raise DesignError(
            f"--to {str(to)!r} already holds {len(clash)} path(s) of other content under "
            f"the examples' names ({', '.join(sorted(clash))}): choose another directory "
            "(nothing was copied)"
        )
    import export

    done = []
    for s, d in pairs:
        if not os.path.lexists(d):
            export.atomic_write(d, s.read_bytes())
            done.append(d)
    return done
