"""The four targets of a run's cost, each read from the table its benchmark wrote (no
measurement here): ``docs/bench/targets.csv``, which the README shows.

* ``rodsim run configs/default.yaml`` against its warm compute (``startup.csv``, target 2x);
* a fresh clone's kernel build against its ``pip install`` (``compile.csv``, at most 1x);
* ``make figures`` from scratch, wall time (``figures.csv``, 30 s);
* a real run's marginal step against its kernel, the step with its embedded error estimate
  (``marginal.csv``, 1.5x); and the ring's, whose error still comes from a companion run.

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
    rows = [
        ("rodsim run configs/default.yaml / its warm compute", ratio, "x", 2.0),
        ("a fresh clone's kernel build / its pip install", build / pip, "x", 1.0),
        ("make figures from scratch (wall)", figures, "s", 30.0),
        ("a real run's marginal step / the step with its estimate", step, "x", 1.5),
        ("the same / the bare step, no estimate", bare, "x", 1.5),
        ("the ring's real run / its bare run (a companion run still)", ring, "x", 1.5),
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
