"""Every local link and image of the README and the docs pages points at a file of the
repository (CI runs on a fresh clone, so an ignored or uncommitted figure fails here)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def local_links(text: str) -> list[str]:
    """Targets of Markdown links and images that are not URLs."""
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


def test_the_link_pattern_finds_links_and_skips_urls():
    text = "![f](docs/figures/a.png) [p](docs/model.md#4-fracture) [u](https://x.org/a)"
    assert local_links(text) == ["docs/figures/a.png", "docs/model.md"]


def test_every_local_link_resolves():
    missing = []
    for page in PAGES:
        for target in local_links(page.read_text(encoding="utf-8")):
            if not (page.parent / target).exists():
                missing.append(f"{page.relative_to(ROOT)}: {target}")
    assert not missing, "\n".join(missing)
    assert local_links((ROOT / "README.md").read_text())  # the README has links to check
