"""Regenerate docs/config-reference.md from the schema (tests check it).

python scripts/update_config_reference.py
"""

from __future__ import annotations

from pathlib import Path

from lsmshock.config import config_reference

BEGIN, END = "<!-- config-reference:begin -->\n", "<!-- config-reference:end -->"


def main() -> None:
    path = Path(__file__).resolve().parents[1] / "docs" / "config-reference.md"
    text = path.read_text()
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + config_reference() + END + tail)
    print(f"updated {path}")


if __name__ == "__main__":
    main()
