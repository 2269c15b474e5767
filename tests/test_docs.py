"""The docs are self-contained: they cite only what is in the repository.

(The Sphinx build of ``docs/`` runs in ``make docs``, part of ``make test``.)
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

# Citations of documents that are not in the repository.
OUTSIDE = re.compile(r"DESIGN(\.md| §)|\.\./shared")
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".ipynb", ".xacro", ".txt", ".cfg"}
# Files allowed to cite a DESIGN section while another branch fixes them: none left.
PENDING: set[str] = set()
# [text](target) in Markdown
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = ["README.md", "CHANGELOG.md", *sorted(f"docs/{page.name}" for page in DOCS.glob("*.md"))]


def tracked_files(repo_root: Path) -> list[str]:
    listed = subprocess.run(
        ["git", "ls-files"], cwd=repo_root, capture_output=True, text=True, check=False
    )
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    return [name for name in listed.stdout.splitlines() if Path(name).suffix in TEXT_SUFFIXES]


def test_nothing_cites_a_document_outside_the_repository(repo_root: Path) -> None:
    this = Path(__file__).resolve().relative_to(repo_root).as_posix()
    citing = []
    for name in tracked_files(repo_root):
        if name == this or name in PENDING:
            continue
        path = repo_root / name
        if path.is_symlink() or not path.is_file():
            continue
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if OUTSIDE.search(line):
                citing.append(f"{name}:{number}: {line.strip()}")
    assert not citing, "cite docs/mathematics.md etc. instead:\n" + "\n".join(citing)


def heading_anchors(markdown: str) -> set[str]:
    """The anchors GitHub and MyST (``myst_heading_anchors``) give the headings."""
    anchors = set()
    for line in markdown.splitlines():
        if line.startswith("#"):
            text = line.lstrip("#").strip().lower()
            text = re.sub(r"[^\w\- ]", "", text)
            anchors.add(text.replace(" ", "-"))
    return anchors


@pytest.mark.parametrize("page", PAGES)
def test_every_relative_link_of_a_page_exists(repo_root: Path, page: str) -> None:
    path = repo_root / page
    targets = [m.group(1) for m in LINK.finditer(path.read_text())]
    local = [t for t in targets if not re.match(r"[a-z]+:", t)]
    assert page != "README.md" or local, "the README links to its docs"
    for target in local:
        file, _, anchor = target.partition("#")
        linked = path.parent / file if file else path
        assert linked.exists(), f"{page} links to {target}, which does not exist"
        if anchor and linked.suffix == ".md":
            assert anchor in heading_anchors(linked.read_text()), f"{page}: no #{anchor}"
