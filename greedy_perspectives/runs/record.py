"""The record of one run: its JSON object, its per-step CSV and the file stem they are written under.

A run is one planner on one scenario and start configuration. :func:`run_record` turns its
:class:`~greedy_perspectives.planners.PlanResult` and :class:`~greedy_perspectives.metrics.RunMetrics`
into the JSON object documented in ``docs/cli.md`` (a stable interface: keys are only ever added);
:func:`write_run` writes that JSON and a per-step CSV atomically, the CSV first, so a run counts as
done exactly when its JSON exists. Floats are written with ``repr`` (round-trip exact); non-finite
floats become ``null``.

The stem names the scenario by its ``name``, so two different scenarios with one name (a copied
folder that kept ``name: split``) would share file names. Every record carries
``scenario_digest`` (:func:`scenario_digest`: what the scenario holds, not where it lies or what
it is called), and :func:`check_same_scenario` refuses to write over, or count as done, a run
file whose digest differs (files of versions before the digest are taken as they are).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..files import write_json_atomic, write_text_atomic
from ..geometry import SceneGeometry
from ..metrics import RunMetrics
from ..planners import PlanResult
from ..scenario import Scenario
from .inputs import InputError

__all__ = ["run_stem", "run_record", "write_run", "run_dir", "scenario_digest", "check_same_scenario"]


def scenario_digest(sc: Scenario) -> str:
    """12 hex digits of a SHA-256 over what ``sc`` holds (world, height map, actors with their
    trajectories, robots, starts, planner and formation settings), not its name, text or files."""
    from ..scenario.describe import summary

    d = summary(sc)
    for key in ("name", "description", "path", "starts_file"):
        d.pop(key, None)
    d["world"].pop("height_map_file", None)
    h = hashlib.sha256(json.dumps(d, sort_keys=True).encode())
    h.update(np.ascontiguousarray(sc.world.height_map, dtype=np.float64).tobytes())
    for a in sc.actors:
        h.update(np.ascontiguousarray(a.trajectory, dtype=np.float64).tobytes())
    return h.hexdigest()[:12]


def check_same_scenario(folder: str | os.PathLike[str], stem: str, digest: str, source: str) -> bool:
    """Whether ``<folder>/<stem>.json`` exists; raises :class:`~.inputs.InputError` (param ``out``)
    when it holds a run of another scenario of the same name (its ``scenario_digest`` differs)."""
    path = Path(folder) / f"{stem}.json"
    if not path.is_file():
        return False
    try:
        theirs = json.loads(path.read_text()).get("scenario_digest")
    except (OSError, ValueError, AttributeError):
        return True  # unreadable: left to the report, which says so
    if theirs is not None and theirs != digest:
        raise InputError(f"{path} holds a run of another scenario with the same name (scenario digest {theirs}; "
                         f"{source} is {digest}): give the scenario its own name (its `name:` key) or use "
                         "another output folder", "out")
    return True


def run_stem(scenario: str, planner: str, start: int | None, compat: str, robots: int | None = None) -> str:
    """File name stem of a run: ``split-sequential-3``, ``large-sequential-k05-2``,
    ``split-formation-authors-code`` (``<scenario>-<planner>[-k<robots>][-<start>][-<compat>]``)."""
    s = f"{scenario}-{planner}" + ("" if robots is None else f"-k{robots:02d}") + ("" if start is None else f"-{start}")
    return s + ("" if compat == "paper" else f"-{compat}")


def run_dir(out: str | os.PathLike[str]) -> Path:
    """Where a sweep writes its runs: ``<out>/runs``."""
    return Path(out) / "runs"


def _clean(x: Any) -> Any:
    """``x`` with numpy scalars made Python numbers and non-finite floats made ``None`` (JSON-safe)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (np.floating,)):
        return _clean(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def wrapped_poses(poses: np.ndarray) -> np.ndarray:
    """``(H, 4) float64`` poses with yaw in ``[0, 2 pi)`` rad (the formation's come as ``ang + pi/2``
    up to ``4 pi``); yaws already in range are returned bit for bit."""
    out = np.array(poses, dtype=np.float64)
    out[:, 3] = np.mod(out[:, 3], 2 * math.pi)
    return out


def _trajectories(result: PlanResult) -> list[dict]:
    """Per robot: name, camera tilt (rad), poses (H x [x, y, z, yaw] in m, m, m, rad; yaw in
    [0, 2 pi)), states (with altitude levels ``x, y, level, heading``, and ``levels``), flags."""
    robots = []
    for r in result.robots:
        entry: dict[str, Any] = {"name": r.name, "tilt": r.camera.tilt,
                                 "poses": np.round(wrapped_poses(r.poses), 9).tolist(),
                                 "states_explored": int(r.states_explored)}
        if r.states is not None:
            entry["states"] = r.states.tolist()
            if r.states.shape[1] == 4:  # x, y, level, heading: altitude levels (z is in the poses)
                entry["levels"] = r.states[:, 2].tolist()
        if r.stationary is not None:
            entry["stationary"] = r.stationary.astype(int).tolist()
        robots.append(entry)
    return robots


def run_record(result: PlanResult, metrics: RunMetrics, scenario: Scenario) -> dict:
    """The JSON object of one run (``docs/cli.md``); ``scenario`` is the one the run planned on."""
    rec = {
        "scenario": result.scenario,
        "planner": result.planner,
        "start": result.start,
        "compat": result.compat,
        "per_robot_view_reward": metrics.per_robot_view_reward,
        "view_reward": [float(v) for v in result.view_reward],
        "mean_view_reward": metrics.mean_view_reward,
        "objective": result.objective,
        "stationary_reward": result.stationary_reward,
        "collision_rate": metrics.collision_rate,
        "env_collisions": metrics.env_collisions,
        "inter_robot_collisions": metrics.inter_robot_collisions,
        "robots": metrics.robots,
        "robots_counted": metrics.robots_counted,
        "averaging": metrics.averaging,
        "seconds": dict(result.timings),
        "states_explored": list(metrics.states_explored),
        "cache": dict(result.cache),
        "info": result.info,
        "trajectories": _trajectories(result),
        "version": __version__,
        **result.measured,
        "scenario_digest": scenario_digest(scenario),
        # which scenario, exactly: `view` finds it by path (or name) and checks the geometry hash
        "scenario_path": str(scenario.path),
        "geometry": SceneGeometry.from_scenario(scenario).digest(),
    }
    return _clean(rec)


def _csv_text(result: PlanResult) -> str:
    """Per-step CSV: t, R_v(t), and each robot's pose (yaw in [0, 2 pi)) (and state) at t."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["t", "view_reward"]
    for r in result.robots:
        head += [f"{r.name}.{k}" for k in ("x", "y", "z", "yaw")]
        if r.states is not None:
            cols = ("cx", "cy", "level", "heading") if r.states.shape[1] == 4 else ("cx", "cy", "heading")
            head += [f"{r.name}.{k}" for k in cols]
    w.writerow(head)
    poses = [wrapped_poses(r.poses) for r in result.robots]
    for t in range(result.horizon):
        row: list[Any] = [t, repr(float(result.view_reward[t]))]
        for r, p in zip(result.robots, poses):
            row += [repr(float(v)) for v in p[t]]
            if r.states is not None:
                row += [int(v) for v in r.states[t]]
        w.writerow(row)
    return buf.getvalue()


def write_run(folder: str | os.PathLike[str], record: dict, result: PlanResult,
              stem: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.json`` and ``<stem>.csv`` into ``folder`` atomically; returns their paths."""
    folder = Path(folder)
    stem = stem or run_stem(record["scenario"], record["planner"], record["start"], record["compat"])
    js, cs = folder / f"{stem}.json", folder / f"{stem}.csv"
    write_text_atomic(cs, _csv_text(result))
    write_json_atomic(js, record)  # last: a run counts as done once its JSON exists
    return js, cs
