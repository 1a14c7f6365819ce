"""The documentation site builds with warnings as errors, and the README's links into docs/ resolve.

The site is mkdocs.yml over docs/ (`./acrv docs`): mkdocs --strict fails on any warning, which
with the site's validation settings includes a link to a missing page or a missing anchor, a
page left out of the navigation, and a mkdocstrings reference (`::: module`) it cannot resolve.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from markdown.extensions.toc import slugify

REPO_ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)\s]+)\)")
HEADING = re.compile(r"^#{1,6} +(.+?) *#*$", re.MULTILINE)
FENCE = re.compile(r"^```.*?^```$", re.MULTILINE | re.DOTALL)


def anchors(markdown_text: str) -> set[str]:
    """The ids mkdocs' toc extension gives the headings of a page (code blocks left out)."""
    text = FENCE.sub("", markdown_text)
    # inline code renders as its text: slugify what a reader sees
    return {slugify(heading.replace("`", ""), "-") for heading in HEADING.findall(text)}


def broken_docs_links(markdown_text: str, root: Path) -> list[str]:
    """Every link of a page into docs/ whose file (or heading anchor) does not exist under root."""
    broken = []
    for target in LINK.findall(markdown_text):
        path, _, anchor = target.partition("#")
        if not path.startswith("docs/"):
            continue
        file = root / path
        if not file.exists():
            broken.append(f"{target}: no such file")
        elif anchor and (file.is_dir() or anchor not in anchors(file.read_text())):
            broken.append(f"{target}: no heading with that anchor")
    return broken


def test_the_link_check_finds_missing_files_and_anchors(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "page.md").write_text(
        "# Title\n\n## Running an entry: `./acrv run`\n\n```bash\n# not a heading\n```\n"
    )
    page = (
        "[a](docs/page.md) [b](docs/page.md#running-an-entry-acrv-run) [c](docs/) "
        "[d](docs/gone.md) [e](docs/page.md#not-a-heading) [f](https://example.org/docs/x.md)"
    )
    assert broken_docs_links(page, tmp_path) == [
        "docs/gone.md: no such file",
        "docs/page.md#not-a-heading: no heading with that anchor",
    ]


def test_every_readme_link_into_docs_resolves() -> None:
    readme = (REPO_ROOT / "README.md").read_text()
    assert LINK.findall(readme), "the README links nothing"
    assert broken_docs_links(readme, REPO_ROOT) == []


def test_the_readme_stays_within_250_lines() -> None:
    assert len((REPO_ROOT / "README.md").read_text().splitlines()) <= 250


@pytest.mark.slow
def test_the_site_builds_with_warnings_as_errors(tmp_path: Path) -> None:
    site = tmp_path / "site"
    result = subprocess.run(
        [str(REPO_ROOT / "acrv"), "docs", "--site-dir", str(site)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    assert "WARNING" not in result.stderr, result.stderr[-4000:]
    # the API reference is rendered from the docstrings, not left as `::: module` text
    api = (site / "api" / "sim_api" / "index.html").read_text()
    assert 'id="acrv_sim.api.fly"' in api
    assert ":::" not in api
    attitude = (site / "api" / "gnc_attitude" / "index.html").read_text()
    assert 'id="acrv_gnc.attitude_control.Theorem2Check"' in attitude
