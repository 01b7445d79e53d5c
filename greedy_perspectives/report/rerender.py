"""Re-rendering for the report: the only part of the report that builds an oracle or renders.

The report is otherwise a function of the run files. Two analyses and two figures need views the
run files do not hold, so they are computed again here, through the oracle's public interface
(:class:`~greedy_perspectives.oracle.RewardOracle`: ``densities``, ``densities_at``,
``face_areas``, ``face_actor``, ``image``), never through its renderer:

- :func:`split_views`: which actors each robot of the Split plan views at the paper's Fig. "traj"
  times (the fraction of its image showing each actor), and the verdict on that claim;
- :func:`rescore_own_cameras`: the authors-camera runs' trajectories scored with every robot's
  own camera;
- :class:`Rerenderer.views`: the colour first-person views of the trajectory figure and the
  animations.

Every view here is a *plain* render (``inside="near-clip"``: a camera inside an obstacle sees
what OpenGL draws, as a plain face-ID or colour render always did); the plans drawn here are
Sequential plans, whose cameras are never inside an obstacle, so it equals the planners' view.
:class:`Rerenderer` owns one memory-only oracle per scenario (no disk cache: nothing here is
persisted) and closes them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import paper
from ..scenario import Camera, Scenario
from .claims import VIEW_FRACTION
from .data import MODES, Record, ReportData, first_start, plan_inputs

if TYPE_CHECKING:
    from ..oracle import RewardOracle
    from ..oracle.protocol import DensityOracle

__all__ = ["Rerenderer", "PlainViews", "split_views", "view_fractions", "rescore_own_cameras", "PLAIN",
           "evaluate_traj", "evaluate_rescored"]

#: The ``inside`` mode of every view rendered for the report: a plain render.
PLAIN = "near-clip"
#: Renders below this many pixels give exact counts back from float32 densities (24-bit
#: significand: a relative error of 2**-24 moves a count under 2**22 by less than 1/4).
_EXACT_PX = 2 ** 22


class PlainViews:
    """An :class:`~greedy_perspectives.figures.ImageSource` of plain colour views of one oracle."""

    def __init__(self, oracle: RewardOracle):
        self.oracle = oracle

    def image(self, camera: Camera, pose: np.ndarray, t: int, size: tuple[int, int] | None = None) -> np.ndarray:
        """``(height, width, 3) uint8`` plain view (:meth:`RewardOracle.image`, ``inside="near-clip"``)."""
        return self.oracle.image(camera, pose, t, size=size, inside=PLAIN)


class Rerenderer:
    """One memory-only :class:`~greedy_perspectives.oracle.RewardOracle` per scenario, made on
    first use with GL ``backend`` (None: the renderer's default); :meth:`close` closes them all.
    ``gl_info``: the GL renderer's description (for the report's header) once the Split views or
    a figure's views were rendered."""

    def __init__(self, backend: str | None = None) -> None:
        self.backend = backend
        self.oracles: dict[str, RewardOracle] = {}
        self.gl_info: dict[str, Any] | None = None

    def oracle(self, scenario: Scenario) -> RewardOracle:
        """The scenario's oracle (no disk cache)."""
        from ..oracle import RewardOracle

        if scenario.name not in self.oracles:
            self.oracles[scenario.name] = RewardOracle(scenario, cache_dir=False, backend=self.backend)
        return self.oracles[scenario.name]

    def note_gl(self, scenario: Scenario) -> None:
        """Record the GL description of the scenario's oracle (it has rendered)."""
        if self.gl_info is None:
            self.gl_info = self.oracle(scenario).renderer.info

    def views(self, scenario: Scenario) -> PlainViews:
        """Plain colour views of the scenario, for the figures."""
        views = PlainViews(self.oracle(scenario))
        self.note_gl(scenario)
        return views

    def close(self) -> None:
        """Close every oracle (idempotent; errors at shutdown are ignored)."""
        for o in self.oracles.values():
            try:
                o.close()
            except Exception:  # pragma: no cover - best effort at shutdown
                pass
        self.oracles.clear()


def view_fractions(oracle: DensityOracle, camera: Camera, pose: np.ndarray, t: int, n_actors: int) -> list[float]:
    """``n_actors`` fractions of the image of ``camera`` at ``pose (4,)`` x, y, z, yaw (m, m, m,
    rad) at step ``t`` that show each actor, from the oracle's plain densities: a face's pixel
    count at render resolution is ``density * area / count_scale`` (densities are float32 of
    ``count * count_scale / area``, so rounding that to the nearest integer is exact for any
    count below 2**22), and the fraction is an actor's pixels over the image's pixels: the same
    numbers as counting a plain face-ID render. Raises ValueError for a render of 2**22 px or more."""
    w, h = camera.render_size
    if w * h >= _EXACT_PX:
        raise ValueError(f"view_fractions: a {w}x{h} px render is too large to recover exact pixel counts "
                         f"from float32 densities (at most {_EXACT_PX - 1} px)")
    dens = oracle.densities_at(camera, np.asarray(pose, dtype=np.float64)[None], int(t), inside=PLAIN)[0]
    counts = np.rint(dens.astype(np.float64) * np.asarray(oracle.face_areas) / camera.count_scale)
    per_actor = np.bincount(np.asarray(oracle.face_actor), weights=counts, minlength=n_actors)
    return [float(c) / (w * h) for c in per_actor]


def _traj_verdict(views: dict[tuple[int, int], list[int]], n: int, n_actors: int,
                  times: tuple[int, ...]) -> tuple[bool, list[str], list[bool]]:
    """The Fig. "traj" verdict from the actors each of ``n`` robots views at each time: all see
    every actor at the first and last time; at the middle time each sees exactly one, with the
    robots split evenly over the actors. Returns (verdict, description per time, verdict per time)."""
    desc, ok, parts = [], True, []
    for j, t in enumerate(times):
        vt = [views.get((i, t)) for i in range(n)]
        if any(v is None for v in vt):
            ok = False
            desc.append(f"t={t}: beyond the horizon")
            parts.append(False)
            continue
        both = sum(len(v) == n_actors for v in vt)  # type: ignore[arg-type]
        if j == 1:  # the middle time: pairs, each viewing one actor
            single = [v[0] for v in vt if len(v) == 1]  # type: ignore[arg-type, index]
            per_actor = [single.count(a) for a in range(n_actors)]
            good = len(single) == n and all(c == n // n_actors for c in per_actor)
            desc.append(f"t={t}: {len(single)}/{n} view one actor (robots per actor: "
                        + ", ".join(str(c) for c in per_actor) + ")")
        else:
            good = both == n
            desc.append(f"t={t}: {both}/{n} view both actors")
        ok &= good
        parts.append(bool(good))
    return bool(ok), desc, parts


def split_views(record: Record, scenario: Scenario, oracle: DensityOracle,
                times: tuple[int, ...] = paper.TRAJ_TIMES) -> dict[str, Any]:
    """Per robot and time in ``times``: the fraction of the robot's image showing each actor
    (:func:`view_fractions`, at the planning resolution), and the verdict on the paper's Fig.
    "traj" claim. Returns ``fractions`` ``{(robot, t): [fraction per actor]}``, ``views``
    ``{(robot, t): [actors with fraction >= VIEW_FRACTION]}``, ``verdict``, ``summary`` (text),
    ``parts`` (verdict per time), and the record's ``start`` and ``compat``."""
    poses, cams, _ = plan_inputs(record, scenario)
    fractions: dict[tuple[int, int], list[float]] = {}
    for i, (P, cam) in enumerate(zip(poses, cams)):
        for t in times:
            if t < len(P):
                fractions[(i, t)] = view_fractions(oracle, cam, P[t], t, scenario.n_actors)
    views = {k: [a for a, f in enumerate(v) if f >= VIEW_FRACTION] for k, v in fractions.items()}
    verdict, desc, parts = _traj_verdict(views, len(poses), scenario.n_actors, times)
    return {"fractions": fractions, "views": views, "verdict": verdict, "summary": "; ".join(desc), "parts": parts,
            "start": record["start"], "compat": record["compat"]}


def rescore_own_cameras(records: list[Record], scenario: Scenario, oracle: DensityOracle) -> list[float]:
    """Per-robot view reward of each run's trajectories re-evaluated with every robot's own camera
    (the authors-camera runs report the densities of the camera their state-keyed cache reused):
    the mean over steps of ``R_v(t)`` (paper eq. view_reward) over the robots counted."""
    from ..oracle import view_reward

    out = []
    for r in records:
        dens = []
        for i, tr in enumerate(r["trajectories"]):
            st = np.asarray(tr["states"], dtype=np.int64)
            states = np.concatenate([st, np.arange(len(st))[:, None]], axis=1)
            dens.append(oracle.densities(i, states))
        rv = np.asarray(view_reward(np.stack(dens, axis=1)), dtype=np.float64)
        out.append(float(rv.mean() / r["robots_counted"]))
    return out


def evaluate_traj(data: ReportData, scenarios: dict[str, Scenario], rr: Rerenderer) -> dict[str, dict[str, Any]]:
    """:func:`split_views` of the first Split Sequential run of each mode; a failure becomes
    ``{"error": "not evaluated (...)"}`` (the claim then says so); modes without a run are left out."""
    traj: dict[str, dict[str, Any]] = {}
    for mode in MODES:
        rec = first_start(data, "split", "sequential", mode)
        if rec is not None and "split" in scenarios:
            try:
                traj[mode] = split_views(rec, scenarios["split"], rr.oracle(scenarios["split"]))
                rr.note_gl(scenarios["split"])
            except Exception as exc:
                traj[mode] = {"error": f"not evaluated ({type(exc).__name__}: {exc})"}
    return traj


def evaluate_rescored(data: ReportData, scenarios: dict[str, Scenario], rr: Rerenderer,
                      say: Callable[[str], None]) -> dict[str, list[float] | str]:
    """:func:`rescore_own_cameras` of every scenario's authors-camera quirk runs; a failure becomes
    the text ``"not evaluated (<error type>)"``; scenarios without such runs are left out."""
    rescored: dict[str, list[float] | str] = {}
    for s in paper.SCENARIOS:
        recs = data.get("quirks", s, "sequential", "authors-camera")
        if recs and s in scenarios:
            say(f"report: re-scoring {len(recs)} authors-camera runs of {s} with each robot's own camera")
            try:
                rescored[s] = rescore_own_cameras(recs, scenarios[s], rr.oracle(scenarios[s]))
            except Exception as exc:
                rescored[s] = f"not evaluated ({type(exc).__name__})"
    return rescored
