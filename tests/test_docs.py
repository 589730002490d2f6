"""The reference pages point at what exists: every relative Markdown link of README.md, RELIABILITY.md
and docs/*.md, and every repository path they (and the vehicle files) cite (``hybrid_sim/...``, ``tests/...``, ...), names a
file or folder of the checkout."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", REPO / "RELIABILITY.md", *sorted((REPO / "docs").glob("*.md")),
         *sorted((REPO / "hybrid_sim" / "model" / "vehicles").glob("*.yaml"))]  # the vehicle files cite pages too
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)[^)]*\)")
# a file with an extension, or a folder written with its trailing slash (``hybrid_sim/vehicle`` is a key)
CITED = re.compile(r"(?<![\w/.-])((?:hybrid_sim|tests|benchmarks|docs|tools|launch|config|examples|msg_defs)/"
                   r"(?:[A-Za-z0-9_.-]+/)*(?:[A-Za-z0-9_-]+\.(?:py|md|yaml|csv|xml|sh|json|png|toml|mcap|msg|html|txt)\b)?)")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_links_and_cited_paths_exist(page: Path) -> None:
    text = page.read_text(encoding="utf-8")
    missing = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL or an anchor of the page itself
        if not (page.parent / target.split("#")[0]).exists():
            missing.append(f"link {target}")
    for path in set(CITED.findall(text)):
        if not (REPO / path).exists():
            missing.append(f"path {path}")
    assert not missing, f"{page.relative_to(REPO)}: {', '.join(sorted(missing))}"
