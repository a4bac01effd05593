"""Render the benchmark CSVs (``docs/bench/*.csv``) into the docs, between markers.

A block ``<!-- bench:NAME -->`` ... ``<!-- /bench:NAME -->`` in ``README.md`` or
``docs/*.md`` is replaced by the table of ``docs/bench/NAME.csv`` and a line saying when, where
and how it was measured.  ``make bench`` runs this last; ``tests/test_docs.py`` checks that the
committed docs equal what this script renders from the committed CSVs, so that no figure in
the docs is typed by hand.  Usage: python benchmarks/report.py [--check]
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
BENCH_DIR = ROOT / "docs" / "bench"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
META = ("date", "machine", "python", "numpy")
BLOCK = re.compile(r"(<!-- bench:([\w-]+) -->\n)(.*?)(<!-- /bench:\2 -->)", re.S)


def fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        if v == 0 or 1e-3 <= abs(v) < 1e5:
            return f"{v:.3g}"
        return f"{v:.2e}"
    return str(v)


def render(name: str) -> str:
    """The markdown of block ``name``."""
    df = pd.read_csv(BENCH_DIR / f"{name}.csv")
    cols = [c for c in df.columns if c not in META]
    if cols == ["text"]:  # verbatim output of a command
        lines = ["```", *df["text"].astype(str), "```"]
    else:
        lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for _, row in df.iterrows():
            lines.append("| " + " | ".join(fmt(row[c]) for c in cols) + " |")
    first = df.iloc[0]
    lines.append("")
    lines.append(
        f"{'Printed' if cols == ['text'] else 'Measured'} by `make bench` on {first['date']}: "
        f"{first['machine']}, Python "
        f"{first['python']}, numpy {first['numpy']} (`docs/bench/{name}.csv`)."
    )
    return "\n".join(lines) + "\n"


def rendered(text: str) -> str:
    return BLOCK.sub(lambda m: m.group(1) + render(m.group(2)) + m.group(4), text)


def main() -> int:
    check = "--check" in sys.argv
    stale = []
    for path in DOCS:
        if not path.exists():
            continue
        text = path.read_text()
        new = rendered(text)
        if new != text:
            stale.append(path.relative_to(ROOT))
            if not check:
                path.write_text(new)
    for p in stale:
        print(("stale: " if check else "updated: ") + str(p))
    return 1 if (check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
