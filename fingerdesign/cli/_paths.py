"""What a command reads and what it writes, checked before it does anything.

Every path a command takes is declared as what it is, with the argparse ``type`` of its
option (:func:`input_path`, :func:`output_path`); :func:`check_paths` then holds every
command to one policy before its work begins:

* an input is what it says it is: a regular file (of at most its kind's size), or a
  directory where a directory is meant; a FIFO, a device, a socket, a loop of symbolic
  links or nothing at all is refused naming what it is (opening a FIFO with no writer
  blocks for ever; ``/dev/zero`` fills the memory);
* no output is an input, nor one of the files of an input directory (a scan's own files,
  a study's database), whatever links lead there; an output path must resolve (a loop
  of symbolic links is refused) and a file's output must not be a directory.

A test walks every subcommand's options and fails on a path option declared neither way
(``tests/fingerdesign/test_hostile_io.py``).
"""

from __future__ import annotations

import os
from pathlib import Path

import rig

from .. import FingerDesignError, examples_folder

__all__ = [
    "OWN_FILES",
    "InputPath",
    "OutputPath",
    "UsageError",
    "check_paths",
    "input_path",
    "output_path",
]

#: what a directory input holds that is its own (written by the command that made it)
OWN_FILES = ("scan.json", "events.jsonl", "samples.bin", "study.db", "lock")


class UsageError(FingerDesignError, ValueError):
    """A command asked for what it cannot do (a missing --out, a path of the wrong kind)."""


def hint(path) -> str:
    """Where the installed example of ``path``'s name is, if it is one (else "")."""
    name = Path(str(path)).name
    p = examples_folder() / name
    if not name.endswith(".toml") or not p.is_file():
        return ""
    copies = "fingerdesign examples --to DIR copies them"
    return f"; the installed example {name} is {str(p)!r} ({copies})"


class InputPath(str):
    """A path a command reads (an argparse value): ``what`` it is, ``kind`` and ``limit``."""

    what: str = "input"
    kind: str = "file"  #: "file", "dir" or "file or dir"
    limit: int | None = None


class OutputPath(str):
    """A path a command writes: ``what`` it is and whether a ``file`` or a ``dir``."""

    what: str = "output"
    kind: str = "file"


def input_path(what: str, kind: str = "file", limit: int | None = rig.MAX_TEXT_BYTES):
    """An argparse ``type`` for an input path (``kind``: "file", "dir", "file or dir")."""

    def convert(text: str) -> InputPath:
        p = InputPath(text)
        p.what, p.kind, p.limit = what, kind, limit
        return p

    convert.__name__ = what  # (argparse names the option's type in its own errors)
    return convert


def output_path(what: str, kind: str = "file"):
    """An argparse ``type`` for an output path (``kind``: "file" or "dir")."""

    def convert(text: str) -> OutputPath:
        p = OutputPath(text)
        p.what, p.kind = what, kind
        return p

    convert.__name__ = what
    return convert


def _resolved(path: str, what: str) -> Path:
    try:
        return Path(path).resolve(strict=False)
    except (RuntimeError, OSError) as err:  # a loop of symbolic links
        raise UsageError(f"{what} {path!r} cannot be resolved: {err}") from err


def _check_input(p: InputPath) -> None:
    kind = rig.kind_of(p)
    if kind == "a symbolic link that loops":
        raise UsageError(f"{p.what} {str(p)!r} is a symbolic link that loops")
    if kind.startswith("nothing"):
        raise UsageError(f"{p.what} {str(p)!r} does not exist{hint(p)}")
    want = {"file": ("a regular file",), "dir": ("a directory",),
            "file or dir": ("a regular file", "a directory")}[p.kind]  # fmt: skip
    if kind not in want:
        raise UsageError(f"{p.what} {str(p)!r} is {kind}, not {' or '.join(want)}")
    if kind == "a regular file":
        rig.check_input(p, p.what, UsageError, p.limit)


def check_paths(values, extra_outputs=()) -> dict:
    """Hold ``values`` (a command's parsed arguments, or any iterable of them) to the policy.

    ``extra_outputs``: more paths the command will write ((path, what) pairs), known
    before its work. Returns what no output may replace (every input, resolved, and an
    input directory's own files, each with what it is): the command runs inside
    ``export.guarding`` of it, so that a file whose name is known only later (one of a
    directory output's files) is held to the policy too.
    """
    vals = list(vars(values).values()) if hasattr(values, "__dict__") else list(values)
    flat = []
    for v in vals:
        flat.extend(v if isinstance(v, list | tuple) else [v])
    inputs = [v for v in flat if isinstance(v, InputPath)]
    outputs = [(v, v.what, v.kind) for v in flat if isinstance(v, OutputPath)]
    outputs += [(str(p), what, "file") for p, what in extra_outputs]
    # a directory output's own files (a scan's, a study's), written without atomic_write
    outputs += [(str(Path(v) / name), f"{what}'s {name}", "file") for v, what, kind in
                list(outputs) if kind == "dir" for name in OWN_FILES]  # fmt: skip
    for p in inputs:
        _check_input(p)
    taken: dict[Path, str] = {}  # what an output may not be: every input, resolved
    for p in inputs:
        r = _resolved(p, p.what)
        taken[r] = _label(p)
        if r.is_dir():
            for name in OWN_FILES:
                if (r / name).exists():
                    taken[(r / name).resolve()] = f"{_label(p)}'s own {name}"
    for path, what, kind in outputs:
        r = _resolved(path, what)
        for q, label in taken.items():
            if r == q or (r.exists() and q.exists() and _same(r, q)):
                if kind == "dir" and q.is_dir():
                    continue  # (writing into an input directory: its own files are guarded)
                raise UsageError(
                    f"{what} {path!r} is {label}, which writing would destroy: choose another"
                )
        if kind == "file" and r.is_dir():
            raise UsageError(f"{what} {path!r} is a directory; give a file's name")
        if kind == "file" and r.exists() and not r.is_file():  # a device, a FIFO: lost
            raise UsageError(
                f"{what} {path!r} is {rig.kind_of(r)}, not a regular file; give a file's name"
            )
        if kind == "dir" and r.exists() and not r.is_dir():
            raise UsageError(f"{what} {path!r} is {rig.kind_of(r)}, not a directory")
        up = r.parent  # the nearest folder that exists above it must be one (a file there:
        while not up.exists() and up != up.parent:  # "[Errno 17] File exists")
            up = up.parent
        if up.exists() and not up.is_dir():
            raise UsageError(
                f"{what} {path!r} cannot be written: {str(up)!r} is {rig.kind_of(up)}, not a "
                "directory"
            )
    return {q: label for q, label in taken.items() if not q.is_dir()}


def _label(p: InputPath) -> str:
    """An input as a message names it: "the design file 'v.toml'", "the --surface 'm.npy'"."""
    return f"the {p.what} {str(p)!r}"


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False
