"""Every ```python block of README.md and of the user guide (docs/book/src/*.md)
runs against the installed bindings, as a reader would paste it: each block on
its own, with the repository's ``crates/`` and ``examples/`` reachable from the
working directory (a fresh temporary directory, which receives whatever the
block writes).

A block whose first line is ``# not run: <reason>`` (it needs files or packages
a reader would have, such as their own robot or Ray) is compiled but not run.
"""

import re
from pathlib import Path

import pytest

from oracle import REPO

DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs" / "book" / "src").glob("*.md"))]
NOT_RUN = re.compile(r"#\s*not run:\s*(.+)")


def python_blocks(path: Path) -> list[tuple[int, str]]:
    """The ```python blocks of a markdown file: (line of the opening fence, code)."""
    blocks, code, start = [], None, 0
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        fence = line.strip()
        if code is None:
            if fence.startswith("```") and fence[3:].strip().split(",")[0] in ("python", "py"):
                code, start = [], number
        elif fence.startswith("```"):
            blocks.append((start, "\n".join(code) + "\n"))
            code = None
        else:
            code.append(line)
    assert code is None, f"{path}: the block at line {start} is never closed"
    return blocks


BLOCKS = [(path, line, code) for path in DOCUMENTS for line, code in python_blocks(path)]


def test_the_documents_have_python_blocks():
    """The collection itself: the README and the guide's API chapters have blocks to run."""
    names = {path.name for path, _, _ in BLOCKS}
    assert {"README.md", "python.md", "robots.md", "logs.md", "balance.md"} <= names
    assert len(BLOCKS) >= 15


@pytest.mark.parametrize(
    ("path", "line", "code"), BLOCKS, ids=[f"{p.relative_to(REPO)}:{n}" for p, n, _ in BLOCKS]
)
def test_python_block_runs(path, line, code, tmp_path, monkeypatch):
    compiled = compile(code, f"{path.relative_to(REPO)}:{line}", "exec")
    first = code.lstrip().splitlines()[0] if code.strip() else ""
    skip = NOT_RUN.match(first)
    if skip:
        pytest.skip(f"not run: {skip.group(1)}")
    for name in ("crates", "examples"):
        (tmp_path / name).symlink_to(REPO / name, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    exec(compiled, {"__name__": "__doc_block__"})
