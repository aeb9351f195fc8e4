"""Every "MODEL.md §n" or "docs/model.md §n" citation in the code, tests, scripts,
configs, docs, README and CHANGELOG (lists such as "§2, §4" or "§5-§7" after the prefix
included) names a section of docs/model.md, a heading "## n." or "### n."."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "docs" / "model.md"
SCANNED = ("lsmshock", "tests", "scripts", "configs", "docs", "README.md", "CHANGELOG.md", ".ci")

NUMBER = re.compile(r"§(\d+[a-z]?)")
#: the prefix, then §n and any §n joined to it by ",", "-", "–" or "and"
CITATION = re.compile(
    r"(?:docs/model|MODEL)\.md[`'\"(\s]*(§\d+[a-z]?(?:\s*(?:,|-|–|and)\s*§\d+[a-z]?)*)"
)
HEADING = re.compile(r"^#{2,3} (\d+[a-z]?)\. ", re.MULTILINE)


def cited(text: str) -> list[tuple[int, str]]:
    """(line, section) of every citation in ``text``, in order."""
    return [
        (text.count("\n", 0, m.start()) + 1, n)
        for m in CITATION.finditer(text)
        for n in NUMBER.findall(m.group(1))
    ]


def sections(markdown: str) -> set[str]:
    return set(HEADING.findall(markdown))


def texts():
    for top in SCANNED:
        base = ROOT / top
        for path in [base] if base.is_file() else sorted(base.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                try:
                    yield path, path.read_text(encoding="utf-8")
                except UnicodeDecodeError:
                    continue


def test_the_page_keeps_the_numbers_the_code_cites():
    expected = {str(n) for n in range(1, 10)} | {"3a", "3b"}
    assert expected <= sections(MODEL.read_text(encoding="utf-8"))


def test_every_citation_resolves():
    known = sections(MODEL.read_text(encoding="utf-8"))
    found, missing = 0, []
    for path, text in texts():
        for line, n in cited(text):
            found += 1
            if n not in known:
                missing.append(f"{path.relative_to(ROOT)}:{line}: §{n}")
    assert found > 40  # the scan sees the code's citations
    assert not missing, "citations of sections docs/model.md lacks:\n" + "\n".join(missing)


def test_a_citation_of_a_missing_section_is_caught():
    known = sections("# Title\n## 1. One\n### 3a. Three a\n## 10. Ten\nno ## 2. here\n")
    assert known == {"1", "3a", "10"}
    # built at run time, so that this file holds no citation of its own
    text = (
        "see MODEL" + ".md §3a, §10 and §1;\n"
        "docs/model" + ".md\n    §2-§3b, and a bare §4 is no citation"
    )
    assert cited(text) == [(1, "3a"), (1, "10"), (1, "1"), (2, "2"), (2, "3b")]
    assert [n for _, n in cited(text) if n not in known] == ["2", "3b"]
