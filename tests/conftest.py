import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def fd_gradient(f, x, eps=1e-6):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        g[i] = (f(x + e) - f(x - e)) / (2 * eps)
    return g


def fd_jacobian(f, x, eps=1e-6):
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * eps))
    return np.array(cols).T


def beam(
    problem,
    *,
    light=None,
    program=None,
    t_end,
    dt,
    integrator="exponential",
    rtol=1e-5,
    atol=1e-7,
    tolerance=0.05,
    shape_every=0.0,
    **scene,
):
    """Run the clamped scene; the result's records as plain lists (``.summary``, ``.events``,
    ``.timeseries``, ``.shapes``)."""
    from rodsim.scenes.base import TimeSettings, run_scene
    from rodsim.scenes.clamped import ClampedScene

    sc = ClampedScene(problem, light=light, program=program, **scene)
    settings = TimeSettings(t_end, dt, integrator, rtol, atol, tolerance, shape_every=shape_every)
    return _records(sc, run_scene(sc, settings))


def ring(
    n,
    light,
    *,
    t_end,
    dt,
    integrator="exponential",
    program=None,
    rtol=1e-5,
    atol=1e-7,
    tolerance=0.05,
    shape_every=0.0,
    **scene,
):
    """Run the ring scene (see :func:`beam`)."""
    from rodsim.scenes.base import TimeSettings, run_scene
    from rodsim.scenes.ring import RingScene
    from rodsim.scenes.ring_contact import ring_problem

    sc = RingScene(ring_problem(n), light=light, program=program, **scene)
    settings = TimeSettings(t_end, dt, integrator, rtol, atol, tolerance, shape_every=shape_every)
    return _records(sc, run_scene(sc, settings))


def _records(scene, res):
    from types import SimpleNamespace

    return SimpleNamespace(
        summary=res.summary,
        events=scene.records.events,
        timeseries=scene.records.timeseries,
        shapes=scene.records.shapes,
        tables=res,
    )


def _proc_children(pid: int) -> list[tuple[int, bytes]]:
    from pathlib import Path

    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if int(stat[1]) == pid:
                out.append((int(d.name), cmd))
    return out


def sweep_workers(pid: int) -> list[int]:
    """The run processes of the sweep ``pid``: the children of its worker server (forkserver),
    or its own multiprocessing children where runs are spawned."""
    workers = []
    for child, cmd in _proc_children(pid):
        if b"forkserver" in cmd:
            workers += [w for w, _ in _proc_children(child)]
        elif b"multiprocessing" in cmd and b"resource_tracker" not in cmd:
            workers.append(child)
    return workers
