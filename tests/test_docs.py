"""The documentation resolves: every link in README.md and docs/, every docs page and every
section of docs/physics.md that the code cites, and the README stays a front door."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
CITATION = re.compile(r'docs/physics\.md,?\s+\(?"([^"]+)"', re.S)


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _headings(page: Path) -> list[str]:
    return [line.lstrip("#").strip() for line in page.read_text().splitlines() if line.startswith("#")]


def test_every_relative_link_resolves() -> None:
    broken = []
    for page in PAGES:
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+://", target) or target.startswith("mailto:"):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists():
                broken.append(f"{page.name}: {target}")
            elif anchor and dest.suffix == ".md" and anchor not in {_slug(h) for h in _headings(dest)}:
                broken.append(f"{page.name}: {target} (no such section)")
    assert broken == []


def test_every_physics_section_the_code_cites_exists() -> None:
    headings = set(_headings(ROOT / "docs" / "physics.md"))
    cited = {}
    for path in (ROOT / "vehstab").rglob("*.py"):
        for name in CITATION.findall(path.read_text()):
            cited.setdefault(" ".join(name.split()), path.name)
    assert cited, "no citation found: the pattern is wrong"
    assert {name: where for name, where in cited.items() if name not in headings} == {}


def test_every_docs_page_the_code_names_exists() -> None:
    named = {m for path in (ROOT / "vehstab").rglob("*.py") for m in re.findall(r"docs/[a-z_]+\.md", path.read_text())}
    assert named and sorted(n for n in named if not (ROOT / n).exists()) == []


def test_no_code_cites_the_team_reference() -> None:
    """physics.md outside the repository is the team's notes; the code cites docs/physics.md."""
    bare = [f"{p.relative_to(ROOT)}" for p in (ROOT / "vehstab").rglob("*.py")
            if re.search(r"(?<!docs/)physics\.md", p.read_text())]
    assert bare == []


def test_readme_is_a_front_door() -> None:
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250
