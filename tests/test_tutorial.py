"""docs/tutorial.md runs as written: every ``python`` block, in order, in one namespace."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"


def blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


def test_the_tutorial_runs(tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    code = blocks(TUTORIAL.read_text())
    assert len(code) >= 8
    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    (tmp_path / "outputs").mkdir()
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "tutorial"}
    for i, block in enumerate(code):
        try:
            exec(compile(block, f"{TUTORIAL.name} block {i + 1}", "exec"), namespace)
        except Exception as exc:  # name the block that broke
            raise AssertionError(f"docs/tutorial.md, python block {i + 1}:\n{block}") from exc
    out = capsys.readouterr().out
    assert "did you mean 'light.intensity'" in out
    sweep = namespace["sweep"]  # the sweep shows what it says: every run ok, both regimes
    assert sweep.ok and set(sweep.results["regime"]) == {"static", "periodic"}
    for name in ("tutorial-beam.pdf", "tutorial-ring.svg", "tutorial-onset.png"):
        assert (tmp_path / "outputs" / name).stat().st_size > 1000
    assert (tmp_path / "outputs" / "tutorial-beam.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (tmp_path / "outputs" / "tutorial-ring.svg").read_bytes()[:400]
