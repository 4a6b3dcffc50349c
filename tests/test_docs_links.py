"""Every relative link in the project's Markdown points at a file or folder that exists.

The published results are read through their links (README → docs/results/… → tables, figures,
per-run rows); a link left behind by a rename sends a reader nowhere, and nothing else would notice.
"""

import pathlib
import re
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
# [text](target) or [text](target#anchor); web links, mail and pure anchors are not files
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")


def project_markdown() -> list[pathlib.Path]:
    """The Markdown files git tracks; without git, every one outside the folders it ignores
    (a user's runs/ and results/ hold tables written by rtmr, which are not the project's)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "*.md"], cwd=ROOT, capture_output=True,
                             check=True, text=True).stdout
        tracked = [ROOT / f for f in out.split("\0") if f and (ROOT / f).exists()]
        if tracked:
            return sorted(tracked)
    except (OSError, subprocess.CalledProcessError):
        pass
    skip = {"venv", "build", "runs", "results", "node_modules"}
    return sorted(p for p in ROOT.glob("**/*.md")
                  if not any(part.startswith(".") for part in p.relative_to(ROOT).parts)
                  and p.relative_to(ROOT).parts[0] not in skip)


MARKDOWN = project_markdown()


def broken_links(path: pathlib.Path) -> list[str]:
    """The relative link targets in ``path`` that do not exist (resolved from its folder)."""
    targets = LINK.findall(path.read_text(encoding="utf-8"))
    return [t for t in targets
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not (path.parent / t).exists()]


def test_the_repository_has_markdown():
    assert ROOT / "README.md" in MARKDOWN
    assert any("docs" in p.parts for p in MARKDOWN)


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path):
    assert broken_links(path) == []


def test_a_broken_link_is_found(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "there.md").write_text("x")
    page.write_text("[ok](there.md) [anchor](there.md#a) [web](https://example.org/x) "
                    "[gone](missing/table.md) [gone too](../nowhere.png#b)")
    assert broken_links(page) == ["missing/table.md", "../nowhere.png"]
