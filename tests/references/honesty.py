"""The honesty survey's configs, and their references (``tests/test_honesty.py``).

Each case is a config that a user might run, spanning the meshes N = 21 to 401, every
integrator, both scenes and both lit faces of the beam.  Its reference is the same physics
(the case's ``physics`` overrides) solved much finer in both the mesh and the time step: the
beam extrapolated in N from three meshes up to N = 401 at rk23 rtol 1e-9 (its own stated
error is printed beside it, at most about 1e-7 relative), the ring stepped at N = 801 with
rk23 at rtol 1e-9 (whose swinging mesh error is about 1e-7 relative there).

``python tests/references/honesty.py`` computes the references once and writes
``honesty.csv`` beside this file (about three minutes); the test reads it.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TABLE = HERE / "honesty.csv"

BEAM = "configs/default.yaml"
RING = "configs/ring_rolling.yaml"

PHYSICS: dict[str, tuple[str, list[str]]] = {
    # the beam's headlines over 20 tau (its period converged): period and first snap time
    "beam-top-10": (BEAM, []),
    "beam-top-m10": (BEAM, ["light.intensity=-10"]),
    "beam-both-20": (BEAM, ["light.faces=both", "light.intensity=20", "light.theta_I=0.5"]),
    "beam-top-15-1.0": (BEAM, ["light.intensity=15", "light.theta_I=1.0"]),
    # the ring's steady velocity (its outer face lit)
    "ring-0.2-1": (RING, ["time.t_end=30"]),
    "ring-0.5-3": (RING, ["time.t_end=30", "light.theta_I=0.5", "light.intensity=3"]),
}

EXP = ["time.integrator=exponential"]
RK = ["time.integrator=rk23"]
EUL = ["time.integrator=euler"]

CASES: list[tuple[str, str, list[str]]] = [
    # (case, physics, the user's own settings)
    *[
        (f"beam-top-10/N{n}/exp{dt}", "beam-top-10", [f"rod.nodes={n}", *EXP, f"time.dt={dt}"])
        for n, dt in ((21, 0.01), (41, 0.01), (61, 0.005), (101, 0.01), (201, 0.002), (401, 0.01))
    ],
    *[
        (f"beam-top-10/N{n}/rk{r}", "beam-top-10", [f"rod.nodes={n}", *RK, f"time.rtol={r}"])
        for n, r in ((21, 1e-4), (51, 1e-5), (101, 1e-6), (201, 1e-4), (401, 1e-6))
    ],
    *[
        (f"beam-top-10/N{n}/euler", "beam-top-10", [f"rod.nodes={n}", *EUL, "time.dt=0.002"])
        for n in (31, 101)
    ],
    *[
        (f"beam-top-m10/N{n}", "beam-top-m10", [f"rod.nodes={n}", *EXP, "time.dt=0.01"])
        for n in (25, 81, 161)
    ],
    *[
        (f"beam-both-20/N{n}/{s[0]}", "beam-both-20", [f"rod.nodes={n}", *s])
        for n, s in ((21, EXP), (61, RK), (121, EXP), (301, RK))
    ],
    *[
        (f"beam-top-15-1.0/N{n}/{s[0]}", "beam-top-15-1.0", [f"rod.nodes={n}", *s])
        for n, s in ((35, EXP), (71, RK), (141, EUL + ["time.dt=0.002"]))
    ],
    *[
        (f"ring-0.2-1/N{n}/{s[0]}", "ring-0.2-1", [f"rod.nodes={n}", *s])
        for n, s in (
            (21, RK),
            (51, RK + ["time.rtol=1e-6"]),
            (101, RK),
            (201, EXP + ["time.dt=0.01"]),
        )
    ],
    *[
        (f"ring-0.5-3/N{n}/{s[0]}", "ring-0.5-3", [f"rod.nodes={n}", *s])
        for n, s in ((31, RK), (61, EUL + ["time.dt=0.01"]), (121, RK + ["time.rtol=1e-6"]))
    ],
]


def reference(physics: str) -> dict[str, float]:
    """The reference headlines of ``physics`` (see the module), with their stated errors."""
    from rodsim import configure
    from rodsim.runs.runner import run

    path, over = PHYSICS[physics]
    if path == BEAM:
        extra = ["time.accuracy=2e-7", "rod.nodes=401"]
    else:
        extra = ["rod.nodes=801", "time.rtol=1e-9", "time.atol=1e-11", "time.tolerance=1"]
    cfg = configure(ROOT / path, [*over, *extra])
    s = run(cfg, frames=False)["summary"]
    keys = ("first_snap_time", "period") if path == BEAM else ("steady_velocity",)
    out = {"physics": physics, "status": s["status"]}
    for k in keys:
        out[k] = s.get(k, float("nan"))
        out[f"{k}_error"] = s.get(f"{k}_error", float("nan"))
    return out


SKIP = ("physics", "status")


def read() -> dict[str, dict[str, float]]:
    """The references as written by :func:`main`."""
    with TABLE.open() as f:
        return {
            r["physics"]: {k: float(v) for k, v in r.items() if v and k not in SKIP}
            for r in csv.DictReader(f)
        }


def main() -> None:
    rows = []
    for name in PHYSICS:
        rows.append(reference(name))
        print(rows[-1], file=sys.stderr, flush=True)
    cols = sorted({k for r in rows for k in r}, key=lambda k: (k != "physics", k))
    with TABLE.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    main()
