"""The README's and docs/'s code blocks run as written.

Python blocks run in a fresh namespace from an empty directory (so what they read comes
through the package, and what they write lands in its ``out/``); a block whose first line
says ``# continues`` runs after the block before it, in the same namespace. A command
line (``fingerdesign ...``) is not run here (the commands have their own tests); every
file it reads must exist: in the repository, or written by the blocks or commands before
it.
"""

import re
import shlex
from pathlib import Path

import pytest

from fingerdesign.cli import _paths as _io
from fingerdesign.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks(page: Path) -> list[tuple[str, str, int]]:
    text = page.read_text(encoding="utf-8")
    return [(m[1], m[2], text.count("\n", 0, m.start()) + 1) for m in FENCE.finditer(text)]


def groups(page: Path) -> list[list[tuple[str, int]]]:
    """The page's Python blocks, those that continue another with it."""
    out: list[list[tuple[str, int]]] = []
    for lang, code, line in blocks(page):
        if lang != "python":
            continue
        if code.startswith("# continues"):
            assert out, f"{page.name}:{line} continues no block"
            out[-1].append((code, line))
        else:
            out.append([(code, line)])
    return out


CASES = [(p, i) for p in PAGES for i in range(len(groups(p)))]


def test_the_pages_have_blocks():
    assert len(groups(ROOT / "README.md")) >= 3


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Where the blocks ran, and which of them have (the commands' inputs may be theirs)."""
    return tmp_path_factory.mktemp("blocks"), set()


@pytest.mark.parametrize(("page", "n"), CASES, ids=[f"{p.name}-{n}" for p, n in CASES])
def test_a_python_block_runs_as_written(page, n, ran, monkeypatch):
    where, done = ran
    monkeypatch.chdir(where)
    namespace: dict = {"__name__": "__docs__"}
    for code, line in groups(page)[n]:
        exec(compile(code, f"{page.name}:{line}", "exec"), namespace)
    done.add((page.name, n))


def commands(page: Path):
    """Each ``fingerdesign`` command line of the page's shell blocks: (argv, its line)."""
    for lang, code, line in blocks(page):
        if lang != "sh":
            continue
        text = code.replace("\\\n", " ")
        for k, row in enumerate(text.splitlines()):
            words = shlex.split(row, comments=True)
            if words and words[0].endswith("fingerdesign"):
                yield words[1:], line + k


def test_every_command_line_reads_files_that_exist(ran):
    where, done = ran
    assert len(done) == len(CASES), "run with the blocks' tests (they write what commands read)"
    parser = build_parser()
    for page in PAGES:
        made: list[Path] = []  # the --out of the commands above
        for argv, line in commands(page):
            args = parser.parse_args(argv)
            for value in vars(args).values():
                if isinstance(value, _io.InputPath):
                    p = Path(value)
                    there = (ROOT / p).exists() or (where / p).exists()
                    there = there or any(p.is_relative_to(d) for d in made)
                    assert there, f"{page.name}:{line}: {value} is nowhere to be read"
                elif isinstance(value, _io.OutputPath):
                    made.append(Path(value))
