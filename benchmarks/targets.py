"""The targets of a run's cost, each read from the table its benchmark wrote (no
measurement here): ``docs/bench/targets.csv``, which the README shows.

* ``rodsim run configs/default.yaml`` against its warm compute (``startup.csv``, target 2x);
* a fresh clone's kernel build against its ``pip install`` (``compile.csv``, at most 1x);
* ``make figures`` from scratch, wall time (``figures.csv``, 30 s);
* a real run's marginal step against its kernel, the step with its embedded error estimate
  (``marginal.csv``, 1.5x); and the ring's, whose error still comes from a companion run;
* the default run with its mesh error against the same run without it (``mesh-cost.csv``,
  1.5x);
* the default beam's period to a true 1e-6 and the ring's velocity to 1e-8, in CPU seconds
  (``precision.csv``: the cheapest row that reaches it; 10 s and 5 s);
* the default beam's cycle to 1e-8 against its time stepping to 1e-4 (``cycle.csv``, at most
  1x).

``make bench`` runs it after those benchmarks.  Usage: python benchmarks/targets.py
"""

from __future__ import annotations

import pandas as pd
from common import BENCH_DIR, ROOT

META = ("date", "machine", "python", "numpy")


def _value(name: str, figure: str, column: str) -> tuple[float, pd.Series]:
    df = pd.read_csv(BENCH_DIR / f"{name}.csv")
    rows = df[df["figure"].str.startswith(figure)]
    if len(rows) != 1:
        raise SystemExit(f"docs/bench/{name}.csv: no single row {figure!r}")
    return float(rows.iloc[0][column]), rows.iloc[0]


def _reached(scene: str, target: float) -> float:
    """The CPU seconds of the cheapest row of ``precision.csv`` whose true error is within
    ``target``, for ``scene``; inf when none is."""
    df = pd.read_csv(BENCH_DIR / "precision.csv")
    ok = df[(df["scene"] == scene) & (df["error"] <= target)]
    return float(ok["cpu_s"].min()) if len(ok) else float("inf")


def main() -> None:
    ratio, meta = _value(
        "startup", "ahead-of-time kernels: the whole command / the compute", "value"
    )
    pip, _ = _value("compile", "pip install", "seconds")
    build, _ = _value("compile", "build the kernels ahead of time in that new", "seconds")
    figures, _ = _value("figures", "make figures from scratch: wall", "seconds")
    step, _ = _value("marginal", "after: the same, its files written (Run.save", "ratio_to_kernel")
    bare, _ = _value(
        "marginal", "after: the same, its files written (Run.save", "ratio_to_bare_step"
    )
    ring, _ = _value("marginal", "ring, rk23: a real run", "ratio_to_bare_step")
    mesh, _ = _value("mesh-cost", "rodsim run configs/default.yaml, the whole command", "ratio")
    cycle, _ = _value("cycle", "cycle to 1e-8 / time stepping to 1e-4", "cpu_s")
    rows = [
        ("rodsim run configs/default.yaml / its warm compute", ratio, "x", 2.0),
        ("a fresh clone's kernel build / its pip install", build / pip, "x", 1.0),
        ("make figures from scratch (wall)", figures, "s", 30.0),
        ("a real run's marginal step / the step with its estimate", step, "x", 1.5),
        ("the same / the bare step, no estimate", bare, "x", 1.5),
        ("the ring's real run / its bare run (a companion run still)", ring, "x", 1.5),
        ("rodsim run configs/default.yaml with its mesh error / without", mesh, "x", 1.5),
        ("the default beam's period to 1e-6, true (CPU)", _reached("beam", 1e-6), "s", 10.0),
        ("the ring's velocity to 1e-8, true (CPU)", _reached("ring", 1e-8), "s", 5.0),
        ("the default beam's cycle to 1e-8 / time stepping to 1e-4 (CPU)", cycle, "x", 1.0),
    ]
    df = pd.DataFrame(
        [
            {
                "target": t,
                "measured": v,
                "unit": u,
                "limit": lim,
                "met": "yes" if v <= lim else "no",
            }
            for t, v, u, lim in rows
        ]
    )
    for key in META:
        df[key] = meta[key]
    path = BENCH_DIR / "targets.csv"
    df.to_csv(path, index=False)
    print(df.to_string(index=False))
    print(f"# wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
