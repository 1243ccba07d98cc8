"""The README and docs/ link to what exists: every relative link names a file, and every #anchor a
heading of it (GitHub's anchor rule: lower case, spaces to hyphens, punctuation dropped)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _anchors(path: Path) -> set[str]:
    out = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return out


def test_every_relative_link_and_anchor_resolves():
    checked = 0
    for page in PAGES:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+://", target):
                continue
            file_part, _, anchor = target.partition("#")
            dest = (page.parent / file_part).resolve() if file_part else page
            assert dest.exists(), f"{page.name}: {target}"
            if anchor:
                assert anchor in _anchors(dest), f"{page.name}: {target}"
            checked += 1
    assert checked >= 8  # the README's documentation list and the cross-references


def test_the_docs_are_the_four_pages_the_readme_lists():
    names = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert names == {"user-guide.md", "reference.md", "validation.md", "performance.md"}
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in names:
        assert f"(docs/{name})" in readme, name
