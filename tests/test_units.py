"""Units (rodsim.core.conventions): every length is in the unit rod.length is given in, and the
physics depends only on the dimensionless Lambda L and l_f / L.

Scaling every length by c and Lambda by 1/c is an exact symmetry of the model (the bending
energy and the light law are invariant, time is in tau): the shapes, mid-heights and
velocities scale by c, the snap times and periods do not change.  A run that broke it (an
absolute length somewhere, a tolerance that does not scale) would fail here.
"""

from __future__ import annotations

import math

import pytest

import rodsim
from rodsim.core.conventions import dimensionless
from rodsim.stepping.accuracy import format_headline, length_unit

C = 2.5  # the scale: a strip 2.5 units long


def _beam(c: float, **time):
    return rodsim.run(
        "configs/default.yaml",
        {
            "rod.nodes": 41,
            "rod.length": c,
            "clamped.end_distance": 0.95 * c,
            "light.intensity": 10.0 / c,
            "time.t_end": 8.0,
            "time.dt": 0.02,
            **time,
        },
    ).summary_dict()


def test_beam_times_do_not_change_and_lengths_scale():
    a, b = _beam(1.0), _beam(C)
    assert a["n_snaps"] == b["n_snaps"] >= 2
    for key in ("first_snap_time",):
        assert b[key] == pytest.approx(a[key], rel=1e-7)
        assert b[f"{key}_error"] == pytest.approx(a[f"{key}_error"], rel=1e-3)


def test_static_beam_mid_height_scales_with_the_length():
    def mid(c):
        return rodsim.run(
            "configs/beam_static_elastica.yaml",
            {"rod.length": c, "clamped.end_distance": 0.9 * c, "rod.nodes": 61},
        ).summary_dict()

    a, b = mid(1.0), mid(C)
    assert b["mid_height"] == pytest.approx(C * a["mid_height"], rel=1e-9)
    assert b["exact_mid_height"] == pytest.approx(C * a["exact_mid_height"], rel=1e-12)
    # and the energy, in B / len, by 1 / c
    assert b["energy"] == pytest.approx(a["energy"] / C, rel=1e-9)


def test_steady_ring_velocity_scales_with_the_length():
    def ring(c):
        return rodsim.run(
            "configs/ring_rolling.yaml",
            {"ring.method": "steady", "rod.nodes": 61, "rod.length": c, "light.intensity": 1 / c},
        ).summary_dict()

    a, b = ring(1.0), ring(C)
    assert math.isfinite(a["steady_velocity"]) and a["steady_velocity"] > 0
    assert b["steady_velocity"] == pytest.approx(C * a["steady_velocity"], rel=1e-7)


def test_the_dimensionless_numbers_and_the_unit_printed():
    cfg = rodsim.configure(
        "configs/default.yaml",
        {"rod.length": 20.0, "clamped.end_distance": 19.0, "light.intensity": 0.5},
    )
    assert dimensionless(cfg) == pytest.approx({"Lambda L": 10.0, "l_f/L": 0.95})
    assert length_unit(1.0) == "L" and length_unit(20.0) == "len"
    line = format_headline(
        {"steady_velocity": 0.5, "steady_velocity_error": 1e-4}, "ring", length_unit(20.0)
    )
    assert "len/tau" in line and "L/tau" not in line
