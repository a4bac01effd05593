"""The photo-actuation law: light absorbed by the faces of the strip and the curvature it drives.

Natural-curvature dynamics (supplement eq. 35, time in units of ``tau``)::

    d kappa0_i / dt + kappa0_i = Lambda f(theta_i - theta_I)

with ``theta_i`` the tangent angle at node ``i`` (average of the adjacent segment angles,
:func:`rodsim.mechanics.rod.node_tangents`).

Geometry and signs (the one place where they are defined)
---------------------------------------------------------
* The light is a parallel beam propagating along ``p = (sin theta_I, -cos theta_I)``:
  ``theta_I = 0`` is straight down, ``theta_I > 0`` tilts the propagation toward ``+e1``.
  It comes *from* ``-p = (-sin theta_I, cos theta_I)``.
* At a node of tangent ``t = (cos phi, sin phi)`` the *top* face has outward normal
  ``n_top = (-sin phi, cos phi)`` (left of the direction of increasing arc length) and the
  *bottom* face ``-n_top``.  For a horizontal strip running along ``+e1`` the top face faces
  up.  A ring is traversed counter-clockwise, so its *outer* face is the bottom face.
* Lambert's cosine law: ``f_top = max(0, n_top . (-p)) = max(0, cos(phi - theta_I))`` and
  ``f_bottom = max(0, -cos(phi - theta_I))``; a face turned away gets nothing (back-face
  cut-off, the ``local`` shadowing).
* Sign of the induced curvature: with ``Lambda > 0`` a lit face contracts, so the strip bends
  toward the lit face: ``+Lambda f_top`` (counter-clockwise turning) for the top face and
  ``-Lambda f_bottom`` for the bottom face.  Both cases are one formula::

      target_i = Lambda * cos(phi_i - theta_I) * [lit face is photo-active]
                 * visible_i * I(x_i) * on(t)

  where the lit face is the top one when ``cos(phi_i - theta_I) > 0``.
* Mirror symmetry: ``theta_I -> -theta_I`` with ``phi -> pi - phi`` and top <-> bottom gives
  ``target -> -target`` (a mirror image turns the other way).

Shadowing
---------
* ``local``: the back-face cut-off only -- exact self-shadowing for a convex shape (a ring).
* ``raycast``: in addition, a node is dark when the ray from it toward the source crosses
  another segment of the rod (the rod shadows itself; nothing else does).  Vectorised
  ``O(N^2)`` (fine for ``N <= 500``); identical to ``local`` on convex shapes, because a ray
  leaving a convex polygon outward never re-enters it.

Intensity profile
-----------------
``uniform`` (``I = 1``) or ``gaussian``: ``I = exp(-(x0 - center)^2 / (2 width^2))`` where
``x0`` is where the ray through the node meets the line ``y = 0`` (so ``center`` and
``width`` are measured along ``e1`` on the substrate, as for the paper's focused LED).

Schedule
--------
The light is on for ``t_on <= t < t_off`` (``t_off = inf`` by default).  The switch times are
breakpoints: the time loop steps exactly onto them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rodsim.core import registry

__all__ = [
    "FACES",
    "SHADOWING",
    "PROFILES",
    "Light",
    "lit_cosine",
    "lit_cosine_curvature",
    "lit_cosine_slope",
    "raycast_visible",
    "target",
]

FACES = registry.FACES
for _name, _doc in (
    ("top", "the face on the left of the tangent (the beam's upper face)"),
    ("bottom", "the face on the right of the tangent"),
    ("both", "both faces (each lit where it faces the light)"),
    ("outer", "the outer face of a counter-clockwise ring (its bottom face)"),
):
    FACES.register(_name, doc=_doc)

SHADOWING = registry.SHADOWING
SHADOWING.register("local", doc="a face turned away from the light is dark (exact when convex)")
SHADOWING.register("raycast", doc="rays from the light: the rod shadows itself")

PROFILES = registry.PROFILES
PROFILES.register("uniform", doc="the same intensity everywhere")
PROFILES.register("gaussian", doc="a gaussian spot on the ground (light.center, light.width)")


@dataclass(frozen=True)
class Light:
    """A parallel light beam.

    Parameters
    ----------
    theta_I : float
        Angle from the downward vertical (rad).
    intensity : float
        ``Lambda`` (1/L), signed.
    faces : {"top", "bottom", "both", "outer"}
        Photo-active faces (``outer``: the outer face of a counter-clockwise ring).
    shadowing : {"local", "raycast"}
    profile : {"uniform", "gaussian"}
    center, width : float
        Gaussian profile centre and width along ``e1`` (units of L).
    t_on, t_off : float
        The light is on for ``t_on <= t < t_off`` (units of tau).
    """

    theta_I: float = 0.0
    intensity: float = 1.0
    faces: str = "top"
    shadowing: str = "local"
    profile: str = "uniform"
    center: float = 0.0
    width: float = 1.0
    t_on: float = 0.0
    t_off: float = float("inf")

    def __post_init__(self) -> None:
        if self.faces not in FACES:
            raise ValueError(f"faces must be one of {FACES}, got {self.faces!r}")
        if self.shadowing not in SHADOWING:
            raise ValueError(f"shadowing must be one of {SHADOWING}, got {self.shadowing!r}")
        if self.profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {self.profile!r}")
        if self.profile == "gaussian" and not self.width > 0:
            raise ValueError(f"gaussian width must be > 0, got {self.width!r}")
        if not self.t_off > self.t_on:
            raise ValueError(f"t_off ({self.t_off}) must be > t_on ({self.t_on})")

    @classmethod
    def from_config(cls, section: dict) -> Light:
        """The light of a config's ``light`` section (all keys resolved)."""
        keys = (
            "theta_I",
            "intensity",
            "faces",
            "shadowing",
            "profile",
            "center",
            "width",
            "t_on",
            "t_off",
        )
        return cls(**{k: section[k] for k in keys})

    @property
    def source_direction(self) -> np.ndarray:
        """Unit vector pointing toward the source, ``-p``."""
        return np.array([-np.sin(self.theta_I), np.cos(self.theta_I)])

    def is_on(self, t: float) -> bool:
        return self.t_on <= t < self.t_off

    def breakpoints(self) -> tuple[float, ...]:
        """Times where the right-hand side is discontinuous."""
        return tuple(b for b in (self.t_on, self.t_off) if np.isfinite(b))

    def profile_factor(self, points: np.ndarray) -> np.ndarray:
        """Intensity profile ``I`` at the given points (shape ``(n, 2)``)."""
        if self.profile == "uniform":
            return np.ones(points.shape[0])
        x0 = points[:, 0] + points[:, 1] * np.tan(self.theta_I)
        return np.exp(-0.5 * ((x0 - self.center) / self.width) ** 2)


def lit_cosine(phi: np.ndarray, theta_I: float, faces: str) -> np.ndarray:
    """Signed Lambert factor ``cos(phi - theta_I) * [lit face is photo-active]``.

    Positive where the top face is lit (and active), negative where the bottom face is lit
    (and active), zero otherwise.  ``|value|`` is the absorbed fraction ``f``.
    """
    c = np.cos(np.asarray(phi, dtype=float) - theta_I)
    return np.where(_active(c, faces), c, 0.0)


def _active(c: np.ndarray, faces: str) -> np.ndarray:
    """Where the lit face (top where ``c = cos(phi - theta_I) > 0``) is photo-active."""
    if faces == "both":
        return np.ones(c.shape, dtype=bool)
    if faces == "top":
        return c > 0
    if faces in ("bottom", "outer"):
        return c < 0
    raise ValueError(f"faces must be one of {FACES}, got {faces!r}")


def lit_cosine_slope(phi: np.ndarray, theta_I: float, faces: str) -> np.ndarray:
    """``d/dphi`` of :func:`lit_cosine`: ``-sin(phi - theta_I)`` where the factor is lit and
    active, 0 elsewhere (at the lit/dark boundary, ``cos = 0``, the one-sided value of the
    dark side; the factor is continuous there)."""
    d = np.asarray(phi, dtype=float) - theta_I
    return np.where(_active(np.cos(d), faces), -np.sin(d), 0.0)


def lit_cosine_curvature(phi: np.ndarray, theta_I: float, faces: str) -> np.ndarray:
    """``d^2/dphi^2`` of :func:`lit_cosine`: ``-cos(phi - theta_I)`` where the factor is lit
    and active, 0 elsewhere (one-sided at the lit/dark boundary, as the slope)."""
    d = np.asarray(phi, dtype=float) - theta_I
    c = np.cos(d)
    return np.where(_active(c, faces), -c, 0.0)


def raycast_visible(
    query: np.ndarray,
    query_nodes: np.ndarray,
    nodes: np.ndarray,
    direction: np.ndarray,
    closed: bool = False,
) -> np.ndarray:
    """Whether the ray ``q + t d`` (``t > 0``) from each query node misses every segment.

    Parameters
    ----------
    query : ndarray, shape (n, 2)
        Ray origins (nodes of the rod).
    query_nodes : ndarray of int, shape (n,)
        Their node indices (segments touching the node itself are ignored).
    nodes : ndarray, shape (N, 2)
        Rod node positions; segment ``j`` joins nodes ``j`` and ``j + 1``.
    direction : ndarray, shape (2,)
        Unit vector toward the source.
    closed : bool
        Ring: node ``N-1`` is node 0, so segments ``0`` and ``N-2`` both touch node 0.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    a = nodes[:-1]
    b = nodes[1:]
    seg_ids = np.arange(a.shape[0])
    edge = b - a  # (S, 2)
    d = direction
    denom = d[0] * edge[:, 1] - d[1] * edge[:, 0]  # cross(d, edge), (S,)
    aq = a[None, :, :] - query[:, None, :]  # (n, S, 2)
    cross_aq_e = aq[..., 0] * edge[None, :, 1] - aq[..., 1] * edge[None, :, 0]
    cross_aq_d = aq[..., 0] * d[1] - aq[..., 1] * d[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross_aq_e / denom[None, :]
        s = cross_aq_d / denom[None, :]
    scale = float(np.max(np.linalg.norm(edge, axis=1), initial=1.0))
    hit = (np.abs(denom)[None, :] > 1e-14 * scale) & (t > 1e-9 * scale)
    hit &= (s >= -1e-12) & (s <= 1 + 1e-12)
    # ignore the segments that touch the query node
    qn = np.asarray(query_nodes)[:, None]
    own = (seg_ids[None, :] == qn) | (seg_ids[None, :] == qn - 1)
    if closed:
        last = nodes.shape[0] - 2
        own |= ((qn == 0) | (qn == nodes.shape[0] - 1)) & (
            (seg_ids[None, :] == 0) | (seg_ids[None, :] == last)
        )
    hit &= ~own
    return ~np.any(hit, axis=1)


def target(
    light: Light,
    t: float,
    points: np.ndarray,
    tangents: np.ndarray,
    visible: np.ndarray | None = None,
) -> np.ndarray:
    """Target natural curvature ``Lambda f`` at the given nodes (1/L), see the module doc.

    Parameters
    ----------
    light : Light
    t : float
        Time (for the schedule).
    points : ndarray, shape (n, 2)
        Lab-frame node positions (for the profile).
    tangents : ndarray, shape (n,)
        Lab-frame tangent angles ``phi`` at the nodes.
    visible : ndarray of bool, optional
        Ray-cast visibility (``raycast`` shadowing); None for ``local``.
    """
    if not light.is_on(t) or light.intensity == 0.0:
        return np.zeros(np.shape(tangents))
    out = light.intensity * lit_cosine(tangents, light.theta_I, light.faces)
    if light.profile != "uniform":
        out = out * light.profile_factor(points)
    if visible is not None:
        out = np.where(visible, out, 0.0)
    return out
