"""Prescribed kappa0 programs: patch ramp, travelling pattern, CSV table."""

import numpy as np
import pytest

from rodsim.mechanics.prescribed import Patch, Table, TableError, Travelling


def test_patch_ramp_and_shapes():
    p = Patch(center=0.5, width=0.2, amplitude=-3.0, rate=2.0)
    s = np.array([0.3, 0.45, 0.5, 0.61])
    np.testing.assert_allclose(p(s, 0.5), [0.0, -1.0, -1.0, 0.0])
    np.testing.assert_allclose(p(s, 10.0), [0.0, -3.0, -3.0, 0.0])  # capped at |A|
    c = Patch(center=0.5, width=0.2, shape="cosine")
    assert c(np.array([0.5]), 0.0)[0] == 1.0 and c(np.array([0.55]), 0.0)[0] == pytest.approx(0.5)
    g = Patch(center=0.0, width=0.1, shape="gaussian")
    assert g(np.array([0.1]), 0.0)[0] == pytest.approx(np.exp(-0.5))
    with pytest.raises(ValueError, match="width"):
        Patch(width=0.0)


def test_travelling_pattern_moves_at_its_speed():
    tr = Travelling(speed=0.2, amplitude=1.0, mode=2, base=5.0)
    s = np.linspace(0, 1, 7)
    np.testing.assert_allclose(tr(s + 0.2 * 1.5, 1.5), tr(s, 0.0))


def test_table_bilinear_and_errors(tmp_path):
    f = tmp_path / "k.csv"
    rows = ["t,s,kappa0"] + [f"{t},{s},{t * 10 + s}" for t in (0.0, 1.0) for s in (0.0, 0.5, 1.0)]
    f.write_text("\n".join(rows) + "\n")
    tab = Table(f)
    np.testing.assert_allclose(tab(np.array([0.25, 0.75]), 0.5), [5.25, 5.75])
    np.testing.assert_allclose(tab(np.array([0.0]), 7.0), [10.0])  # held after the last time
    bad = tmp_path / "bad.csv"
    bad.write_text("t,s,kappa0\n0,0,1\n0,0.5,2\n1,0,3\n")
    with pytest.raises(TableError, match="full"):
        Table(bad)
    with pytest.raises(TableError, match="not found"):
        Table(tmp_path / "missing.csv")
    cols = tmp_path / "cols.csv"
    cols.write_text("time,s,k\n0,0,1\n")
    with pytest.raises(TableError, match="missing column"):
        Table(cols)
