"""The docs stay true: short README, generated numbers, no internal references, live links."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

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


def test_each_committed_figure_is_drawn_from_its_table_and_captioned():
    """docs/figures holds what make figures draws, each figure beside the table it plots (its
    metadata carries the table's hash) and captioned in docs/figures.md; make figures-check
    redraws them from the configs and compares."""
    from PIL import Image

    from rodsim.plots.figures import table_stamp

    figures = ROOT / "docs" / "figures"
    makefile = (ROOT / "Makefile").read_text()
    listed = set(re.findall(r"([\w-]+)\.png", makefile.split("FIGURES :=")[1].split("\n\n")[0]))
    pngs = {p.stem for p in figures.glob("*.png")}
    assert pngs == listed
    captions = (ROOT / "docs" / "figures.md").read_text()
    for name in sorted(pngs):
        with Image.open(figures / f"{name}.png") as im:
            stamp = im.info.get("Description")
        assert stamp == table_stamp((figures / f"{name}.csv").read_text()), name
        assert f"<!-- figure:{name} -->" in captions and f"(figures/{name}.png)" in captions


def test_the_figures_check_finds_a_stale_table(tmp_path):
    sys.path.insert(0, str(ROOT / "tests"))
    from check_figures import differences

    fresh, committed = tmp_path / "fresh", tmp_path / "docs"
    for d, v in ((fresh, 0.25), (committed, 0.25)):
        d.mkdir()
        (d / "f.png").write_bytes(b"")
        (d / "f.csv").write_text(f"theta_I,v,regime\n0.1,{v},rolling\n")
    assert differences(fresh, committed) == []
    (fresh / "f.csv").write_text("theta_I,v,regime\n0.1,0.2501,rolling\n")  # 4e-4: ok
    assert differences(fresh, committed) == []
    (fresh / "f.csv").write_text("theta_I,v,regime\n0.1,0.2505,rolling\n")
    assert differences(fresh, committed) and "column v" in differences(fresh, committed)[0]
    (fresh / "f.csv").write_text("theta_I,v,regime\n0.1,0.25,resting\n")
    assert "column regime" in differences(fresh, committed)[0]
    # a time series sampled at other steps (an adaptive run on another CPU) is compared on
    # the committed times; a changed one is stale
    t_old = np.linspace(0, 1, 11)
    t_new = np.linspace(0, 1, 14)
    for d, t in ((committed, t_old), (fresh, t_new)):
        pd.DataFrame({"Lambda": 1.0, "t": t, "distance": 2 * t}).to_csv(d / "f.csv", index=False)
    assert differences(fresh, committed) == []
    pd.DataFrame({"Lambda": 1.0, "t": t_new, "distance": 2.1 * t_new}).to_csv(
        fresh / "f.csv", index=False
    )
    assert "column distance" in differences(fresh, committed)[0]
    (fresh / "g.png").write_bytes(b"")
    assert any("g.png" in p for p in differences(fresh, committed))


def test_the_code_the_docs_name_exists():
    """Every ``rodsim/...py`` path and every ``rodsim.a.b`` module the docs name is in the
    tree (an attribute after the module, ``rodsim.core.table.Table``, is looked up in it), so
    that a move of the code cannot leave the docs pointing at nothing."""
    import importlib

    missing = []
    for path in DOCS:
        text = path.read_text()
        for rel in set(re.findall(r"\b(rodsim/[\w/]+\.py|cli/\w+\.py)\b", text)):
            if not (ROOT / rel).is_file():
                missing.append(f"{path.name}: {rel}")
        for dotted in set(re.findall(r"\brodsim(?:\.[a-z_]\w*)+", text)):
            parts = dotted.split(".")
            for i in range(len(parts), 0, -1):
                try:
                    obj = importlib.import_module(".".join(parts[:i]))
                except ImportError:
                    continue
                try:
                    for attr in parts[i:]:
                        obj = getattr(obj, attr)
                except AttributeError:
                    missing.append(f"{path.name}: {dotted}")
                break
            else:
                missing.append(f"{path.name}: {dotted}")
    assert missing == []


def test_every_file_a_make_target_needs_exists(tmp_path):
    """``make -n`` (nothing run) over every target the Makefile declares: a rule that names a
    file the tree no longer has (a module moved, a config renamed) fails here, not on the day
    someone runs ``make figures``."""
    makefile = (ROOT / "Makefile").read_text()
    phony = re.search(r"^\.PHONY:(.*)$", makefile, re.M).group(1).split()
    assert {"run", "test", "figures", "bench"} <= set(phony)
    res = subprocess.run(
        ["make", "-n", *phony, f"FIG={tmp_path}/figures"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert "No rule to make target" not in res.stderr
