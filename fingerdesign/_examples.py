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

__all__ = ["example", "examples"]


def _folder() -> Path:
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
    for p in sorted(_folder().glob("*.toml")):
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
    p = _folder() / str(name)
    if Path(str(name)).name != str(name) or not p.is_file():
        raise DesignError(
            f"example {name!r} is not one of the installed examples: "
            f"{', '.join(examples())} (fingerdesign examples lists them)"
        )
    return p


def hint(path) -> str:
    """Where the installed example of ``path``'s name is, if it is one (else "")."""
    name = Path(str(path)).name
    p = _folder() / name
    if not name.endswith(".toml") or not p.is_file():
        return ""
    copies = "fingerdesign examples --to DIR copies them"
    return f"; the installed example {name} is {str(p)!r} ({copies})"


def schema() -> Path:
    """The design file's schema (every key, its default and its unit), as installed."""
    return Path(str(resources.files("fingerdesign") / "schema.md"))


def sketch() -> Path:
    """The sensor board's Arduino sketch (a directory: ``fingersensor.ino``, ``Makefile``)."""
    return Path(str(resources.files("rig") / "firmware" / "fingersensor"))


def copy_examples(to) -> list[Path]:
    """Copy the examples, the schema and the sketch into ``to``; never over a file.

    Refused, before anything is copied, if a file of the same name is there and differs.
    """
    to = Path(to)
    pairs = [(p, to / p.name) for p in sorted(_folder().glob("*.toml"))]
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
