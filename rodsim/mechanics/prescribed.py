"""Prescribed natural curvature programs ``kappa0(s, t)`` (no light).

Used to study snap-through thresholds of arches with patterned preferred curvature, and to
test the rolling kinematics.  Each program is a callable ``kappa0(s, t)`` returning the natural
curvature (1/L) at arc lengths ``s`` (units of L) and time ``t`` (units of tau).

Scenes discretise a program at the joints by its mean over each joint's cell when the program
offers ``cell_average(a, b, t)`` (exact for a top-hat and mirror symmetric by construction),
else by point values at the joints (:func:`discretize`).

* :class:`Patch` -- ``kappa0 = a(t) chi(s)`` with ``a(t) = sign(A) min(|A|, rate t)``
  (``rate = None``: constant ``A``) and a patch ``chi`` of given centre and width: ``tophat``
  (1 on ``|s - c| < w/2``), ``cosine`` (``cos^2`` bump of total width ``w``) or ``gaussian``
  (standard deviation ``w``).
* :class:`Travelling` -- ``kappa0 = base + A cos(2 pi m (s - c t) / L)``: a pattern moving
  through the material at speed ``c`` (L/tau).
* :class:`Table` -- values on a full ``(t, s)`` grid read from a CSV with columns
  ``t, s, kappa0``, interpolated bilinearly (held constant outside the time range).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rodsim.core import registry
from rodsim.core.table import pd

__all__ = [
    "PROGRAMS",
    "Patch",
    "Table",
    "Travelling",
    "TableError",
    "discretize",
    "program_from_config",
]


def discretize(program, rod, t: float) -> np.ndarray:
    """Natural curvature of ``program`` at the joints of ``rod`` at time ``t`` (1/L).

    Joint ``j`` owns the cell ``[s_j - l_j/2, s_j + l_j/2]`` clipped to ``[0, L]`` (for the
    half-length clamp joints that is ``[0, h/2]`` and ``[L - h/2, L]``).
    """
    s = rod.joint_s
    if hasattr(program, "cell_average"):
        half = 0.5 * rod.h
        a = np.clip(s - half, 0.0, rod.length)
        b = np.clip(s + half, 0.0, rod.length)
        if rod.closed:
            a, b = s - half, s + half
        return np.asarray(program.cell_average(a, b, t), dtype=float)
    return np.asarray(program(s, t), dtype=float) * np.ones(s.size)


class TableError(ValueError):
    """A kappa0 table file that cannot be used (message names the file and the reason)."""


@dataclass(frozen=True)
class Patch:
    center: float = 0.5
    width: float = 0.2
    amplitude: float = 1.0
    rate: float | None = None
    shape: str = "tophat"

    def __post_init__(self) -> None:
        if self.shape not in PATCH_SHAPES:
            raise ValueError(f"patch shape must be tophat, cosine or gaussian, got {self.shape!r}")
        if not self.width > 0:
            raise ValueError(f"patch width must be > 0, got {self.width!r}")
        if self.rate is not None and not self.rate > 0:
            raise ValueError(f"patch rate must be > 0, got {self.rate!r}")

    def amplitude_at(self, t: float) -> float:
        if self.rate is None:
            return self.amplitude
        return float(np.sign(self.amplitude) * min(abs(self.amplitude), self.rate * t))

    def profile(self, s: np.ndarray) -> np.ndarray:
        u = (np.asarray(s, dtype=float) - self.center) / self.width
        if self.shape == "tophat":
            return (np.abs(u) < 0.5).astype(float)
        if self.shape == "cosine":
            return np.where(np.abs(u) < 0.5, np.cos(np.pi * u) ** 2, 0.0)
        return np.exp(-0.5 * u**2)

    def __call__(self, s: np.ndarray, t: float) -> np.ndarray:
        return self.amplitude_at(t) * self.profile(s)

    def cell_average(self, a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
        """Mean of ``kappa0`` over each cell ``[a_j, b_j]`` (exact for the top-hat)."""
        amp = self.amplitude_at(t)
        lo, hi = self.center - 0.5 * self.width, self.center + 0.5 * self.width
        if self.shape == "tophat":
            overlap = np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0.0, None)
            return amp * overlap / (b - a)
        # smooth shapes: 3-point Gauss-Legendre per cell (exact to O(h^6))
        mid, half = 0.5 * (a + b), 0.5 * (b - a)
        xg = np.sqrt(3.0 / 5.0)
        vals = (
            5 * self.profile(mid - xg * half)
            + 8 * self.profile(mid)
            + 5 * self.profile(mid + xg * half)
        ) / 18.0
        return amp * vals


@dataclass(frozen=True)
class Travelling:
    speed: float = 0.1
    amplitude: float = 1.0
    mode: int = 2
    base: float = 0.0
    length: float = 1.0

    def __call__(self, s: np.ndarray, t: float) -> np.ndarray:
        phase = 2 * np.pi * self.mode * (np.asarray(s, dtype=float) - self.speed * t) / self.length
        return self.base + self.amplitude * np.cos(phase)


class Table:
    """Bilinear interpolation of a ``t, s, kappa0`` CSV on a full grid."""

    def __init__(self, path: str | Path):
        p = Path(path)
        try:
            df = pd.read_csv(p)
        except FileNotFoundError:
            raise TableError(f"{p}: file not found") from None
        except Exception as exc:  # pandas raises several types for malformed CSV
            raise TableError(f"{p}: cannot read CSV ({exc})") from None
        missing = {"t", "s", "kappa0"} - set(df.columns)
        if missing:
            raise TableError(f"{p}: missing column(s) {', '.join(sorted(missing))}")
        if not np.all(np.isfinite(df[["t", "s", "kappa0"]].to_numpy(dtype=float))):
            raise TableError(f"{p}: non-finite values")
        ts = np.unique(df["t"].to_numpy(float))
        ss = np.unique(df["s"].to_numpy(float))
        if len(df) != ts.size * ss.size or df.duplicated(["t", "s"]).any():
            raise TableError(f"{p}: values must form a full (t, s) grid without duplicates")
        grid = df.pivot(index="t", columns="s", values="kappa0").loc[ts, ss].to_numpy(float)
        self.t, self.s, self.values = ts, ss, grid

    def __call__(self, s: np.ndarray, t: float) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        if self.t.size == 1:
            row = self.values[0]
        else:
            tc = min(max(t, self.t[0]), self.t[-1])
            j = int(np.clip(np.searchsorted(self.t, tc) - 1, 0, self.t.size - 2))
            w = (tc - self.t[j]) / (self.t[j + 1] - self.t[j])
            row = (1 - w) * self.values[j] + w * self.values[j + 1]
        return np.interp(s, self.s, row)


def program_from_config(cfg: dict):
    """The program of a config's ``prescribed`` section (all keys resolved)."""
    pr = cfg["prescribed"]
    if pr["program"] == "table":
        return Table(pr["file"])
    if pr["program"] == "travelling":
        return Travelling(
            speed=pr["speed"],
            amplitude=pr["amplitude"],
            mode=pr["mode"],
            base=pr["base"],
            length=cfg["rod"]["length"],
        )
    return Patch(
        center=pr["center"],
        width=pr["width"],
        amplitude=pr["amplitude"],
        rate=pr["rate"] or None,
        shape=pr["shape"],
    )


PROGRAMS = registry.PROGRAMS
"""The programs by name (a config's ``prescribed.program``)."""
PROGRAMS.register("patch", Patch, "a patch of natural curvature, constant or ramped")
PROGRAMS.register("table", Table, "kappa0(s, t) interpolated in a CSV table")
PROGRAMS.register("travelling", Travelling, "a travelling wave of natural curvature")

PATCH_SHAPES = registry.PATCH_SHAPES
PATCH_SHAPES.register("tophat", doc="constant inside the patch")
PATCH_SHAPES.register("cosine", doc="a cos^2 bump of total width prescribed.width")
PATCH_SHAPES.register("gaussian", doc="a gaussian of standard deviation prescribed.width")
