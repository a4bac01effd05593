"""The docs stay true: short README, generated numbers, no internal references, live links."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_readme_is_short_and_has_the_two_setup_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    assert "make run" in text and "make test" in text
    head = "\n".join(text.splitlines()[:12])
    assert "![" in head  # a figure on the first screen


def test_numbers_in_the_docs_come_from_the_bench_files():
    # benchmarks/report.py renders docs/bench/*.csv into the marked blocks; nothing stale
    res = subprocess.run(
        [sys.executable, "benchmarks/report.py", "--check"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    for path in DOCS:
        for name in re.findall(r"<!-- bench:([\w-]+) -->", path.read_text()):
            assert (ROOT / "docs" / "bench" / f"{name}.csv").exists(), (path, name)


def test_no_issue_numbers_in_user_documentation():
    for path in DOCS:
        text = path.read_text()
        assert not re.search(r"\bissue\s*#?\d+|#\d+\b", text, re.I), path


def test_links_and_files_named_in_the_docs_exist():
    for path in DOCS:
        text = path.read_text()
        for target in re.findall(r"\]\(([^)#]+)\)", text):
            if target.startswith("http"):
                continue
            assert (path.parent / target).exists(), (path, target)
        for cfg in re.findall(r"configs/[\w-]+\.yaml", text):
            assert (ROOT / cfg).exists(), (path, cfg)
