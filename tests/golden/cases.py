"""The golden cases: every shipped config, and runs that reach each integrator on each
scene, a prescribed program, raycast shadows, a light schedule and the supplement's schemes.

``python tests/golden/cases.py`` (re)captures ``tests/golden/<case>/`` from the current code;
``tests/test_golden.py`` compares the code with them.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent

EXTRA = {
    "ring-euler": (
        "ring_rolling",
        ["rod.nodes=51", "time.integrator=euler", "time.t_end=16", "ring.window=4"],
    ),
    "ring-exponential": (
        "ring_rolling",
        ["rod.nodes=51", "time.integrator=exponential", "time.t_end=16", "ring.window=4"],
    ),
    "ring-node-shift": (
        "ring_rolling",
        ["rod.nodes=51", "ring.contact=node-shift", "time.t_end=16", "ring.window=4"],
    ),
    "ring-travelling": (
        "ring_rolling",
        [
            "drive=prescribed",
            "prescribed.program=travelling",
            "prescribed.speed=0.07",
            "prescribed.amplitude=3",
            "time.t_end=4",
            "ring.window=1",
        ],
    ),
    "beam-euler": ("default", ["rod.nodes=41", "time.integrator=euler", "time.t_end=8"]),
    "beam-rk23": (
        "default",
        [
            "rod.nodes=41",
            "time.integrator=rk23",
            "time.rtol=1e-4",
            "time.atol=1e-6",
            "time.dt=0.05",
            "time.t_end=8",
        ],
    ),
    "beam-raycast-schedule": (
        "default",
        [
            "rod.nodes=41",
            "light.shadowing=raycast",
            "light.profile=gaussian",
            "light.width=0.5",
            "light.t_off=4",
            "time.t_end=7",
        ],
    ),
    "beam-seed-clamps": ("default", ["rod.nodes=41", "rod.clamp=seed", "time.t_end=6"]),
    "beam-down-negative": (
        "default",
        ["rod.nodes=41", "clamped.direction=down", "light.intensity=-10", "time.t_end=6"],
    ),
}


def cases() -> dict[str, tuple[str, list[str]]]:
    shipped = {p.stem: (p.stem, []) for p in sorted((ROOT / "configs").glob("*.yaml"))}
    return {**shipped, **EXTRA}


def run_case(name: str, backend: str = "numpy"):
    """Run a case on a backend (the golden tables are the numpy reference's)."""
    from rodsim.runs.config import load_config
    from rodsim.runs.runner import run

    stem, overrides = cases()[name]
    return run(
        load_config(ROOT / "configs" / f"{stem}.yaml", [*overrides, f"solver.backend={backend}"])
    )


def capture(names: list[str]) -> None:
    import pandas as pd

    for name in names:
        res = run_case(name)
        out = HERE / name
        out.mkdir(exist_ok=True)
        pd.DataFrame([res["summary"]]).to_csv(out / "summary.csv", index=False)
        res["events"].to_csv(out / "events.csv", index=False)
        res["timeseries"].to_csv(out / "timeseries.csv.gz", index=False)
        print(name, res["summary"].get("status"), res["summary"].get("regime"), flush=True)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    capture(sys.argv[1:] or list(cases()))
