"""The reference pages point at what exists: every relative Markdown link of README.md, RELIABILITY.md
and docs/*.md, and every repository path they (and the vehicle files) cite (``hybrid_sim/...``, ``tests/...``, ...), names a
file or folder of the checkout; and README.md, RELIABILITY.md and docs/*.md are reference pages: no
dates, machine loads, clock times or commit ids (those go to benchmarks/README.md and CHANGELOG.md), and
every ``hybrid_sim.x.y`` name they cite resolves (import, then getattr)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from hybrid_sim.bag import loss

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


REFERENCE_PAGES = [REPO / "README.md", REPO / "RELIABILITY.md", *sorted((REPO / "docs").glob("*.md"))]
JOURNAL = {
    "a date": re.compile(r"\b20\d\d-\d\d-\d\d\b"),
    "a machine load": re.compile(r"\bload (?:average )?~?\d"),
    "a clock time": re.compile(r"\b\d\d:\d\d(?::\d\d)? UTC\b"),
    "a commit id": re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b"),
}
# (page, text): what the patterns match on a reference page that is not a journal entry
NOT_JOURNAL = {
    ("docs/analysis.md", "3f2a9c1d"): "an example of the SHA-1 suffix of a long column file name",
}


@pytest.mark.parametrize("page", REFERENCE_PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_reference_pages_carry_no_dates_loads_clock_times_or_commit_ids(page: Path) -> None:
    """Dated figures with their load go to benchmarks/README.md, history to CHANGELOG.md."""
    name, text = str(page.relative_to(REPO)), page.read_text(encoding="utf-8")
    found = [f"{what} {m.group(0)!r} (line {text.count(chr(10), 0, m.start()) + 1})"
             for what, pattern in JOURNAL.items() for m in pattern.finditer(text)
             if (name, m.group(0)) not in NOT_JOURNAL]
    assert not found, f"{name}: {', '.join(found)}"


DOTTED = re.compile(r"\bhybrid_sim(?:\.[A-Za-z_][A-Za-z0-9_]*)+")
# dotted strings the pages cite that are not Python names: the recorder's custom_data keys
NOT_PYTHON_NAMES = {loss.COMPLETE_KEY, loss.MISSING_KEY, loss.UNVERIFIED_KEY}


def _resolves(dotted: str) -> bool:
    """Whether ``dotted`` is a module of the package, or an attribute (chain) of its longest importable module."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:split]))
        except ModuleNotFoundError:
            continue
        for attr in parts[split:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize("page", REFERENCE_PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_cited_dotted_names_resolve(page: Path) -> None:
    """Every ``hybrid_sim.x.y`` a page cites imports (a module) or is an attribute of one."""
    cited = set(DOTTED.findall(page.read_text(encoding="utf-8"))) - NOT_PYTHON_NAMES
    stale = sorted(name for name in cited if not _resolves(name))
    assert not stale, f"{page.relative_to(REPO)}: {', '.join(stale)}"


def test_workspace_pip_lines_install_every_dependency_rosdep_does_not() -> None:
    """README.md's and docs/ros.md's colcon-workspace ``pip install`` lines name every runtime
    dependency of pyproject.toml that package.xml's rosdep keys (``python3-*``) do not bring."""
    import tomllib

    def name(requirement: str) -> str:
        return re.split(r"[\[<>=!~; ]", requirement.strip().strip("'\""), maxsplit=1)[0].lower()

    wanted = {name(r) for r in tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]}
    rosdep = {{"yaml": "pyyaml"}.get(key, key)
              for key in re.findall(r"<exec_depend>python3-([\w-]+)</exec_depend>", (REPO / "package.xml").read_text())}
    for page in (REPO / "README.md", REPO / "docs" / "ros.md"):
        lines = [line for line in page.read_text().splitlines() if "pip install mcap" in line]
        assert lines, f"{page.name}: no workspace pip line"
        for line in lines:
            named = {name(word) for word in line.split("pip install", 1)[1].split("#", 1)[0].split()}
            assert wanted - rosdep <= named, f"{page.name}: {sorted(wanted - rosdep - named)} missing from {line!r}"
