"""Loading RUNs for the viewer: run files, run folders and results folders, checked against their scenario.

A RUN is one of

- a run file: the JSON object ``plan --out`` writes (``DIR/<stem>.json``), or a file of
  ``plan --json`` lines (one object per line, each a run);
- a run folder: every run file directly in it (``plan --out DIR``);
- a results folder: every run file in its ``runs/`` (``sweep`` / ``reproduce --out DIR``).

A run file is a JSON object with at least ``scenario``, ``planner``, ``view_reward`` (H floats) and
``trajectories`` (per robot ``name``, ``tilt``, ``poses`` H x [x, y, z, yaw]); see docs/cli.md.
Its scenario is found, in order, as the ``scenario`` argument (``view --scenario``), the
``scenario_path`` the run recorded, or a shipped scenario of the recorded name. When the run
carries a ``geometry`` hash (:meth:`SceneGeometry.digest`, written since this viewer) the
scenario's must equal it: a changed scenario is an error, never a silently wrong picture.
``serve`` (:func:`load_served_runs`, :func:`document_runs` for an uploaded document) finds a run's
scenario only among the served ones, by its recorded name, with the same hash check.

Robot cameras: robot ``i`` of a planned run has scenario robot ``i``'s camera (the scaling runs fly
the first k robots); a formation run's robots have the formation camera; either way the tilt is
the one the run recorded. Runs keep the order given; folders are read in sorted file order.
Every problem is a :class:`RunFileError`: one line naming the file and the fix (the CLI exits 2).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import scenario as scenario_mod
from ..errors import GreedyPerspectivesError
from ..geometry import SceneGeometry
from ..planners import compat_flags
from ..scenario import Camera, Scenario

__all__ = ["Run", "RunFileError", "load_runs", "load_served_runs", "parse_records", "read_records", "run_from_record",
           "document_runs", "unique_labels", "MAX_RUNS"]

#: Most runs one page shows (each adds its drones, frustums, trails and coverage to the page).
MAX_RUNS = 16
_REQUIRED = ("scenario", "planner", "view_reward", "trajectories")


class RunFileError(GreedyPerspectivesError, ValueError):
    """A RUN is not a run file, or its scenario is missing or changed. ``reason`` says which, for
    callers that map it to a status (``serve``'s upload): ``not_a_run``, ``unknown_scenario``,
    ``scenario_changed``, ``too_many``, or ``invalid`` (any other problem)."""

    def __init__(self, message: str, reason: str = "invalid"):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True, eq=False)
class Run:
    """One run ready to show: its record, its scenario and its robots' poses and cameras."""

    label: str  # unique on a page: the file stem (``split-sequential-0``), or ``stem#line``
    source: str  # the file it came from
    record: dict  # the run's JSON object as written
    scenario: Scenario  # with the run's robots (``with_robots`` for scaling runs)
    poses: np.ndarray  # (n_robots, T, 4) float64: x, y, z (m), yaw (rad) per step
    cameras: tuple[Camera, ...]  # one per robot
    names: tuple[str, ...]  # robot names
    inside: str  # what a camera inside an obstacle sees, from the run's compat preset

    @property
    def horizon(self) -> int:
        return int(self.poses.shape[1])

    @property
    def view_reward(self) -> np.ndarray:
        """``(T,) float64`` R_v(t) as the run recorded it."""
        return np.asarray(self.record["view_reward"], dtype=np.float64)


def _is_run(obj: object) -> bool:
    return isinstance(obj, dict) and all(k in obj for k in _REQUIRED)


def read_records(path: Path) -> list[tuple[str, dict]]:
    """``(label, record)`` of every run in the file ``path`` (one object, or JSON lines)."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise RunFileError(f"{path}: cannot read it as a run file ({getattr(exc, 'strerror', None) or exc})") from None
    return parse_records(text, str(path), path.stem)


def parse_records(text: str, where: str, stem: str) -> list[tuple[str, dict]]:
    """``(label, record)`` of every run in ``text`` (one JSON object, or JSON lines), labelled
    ``stem`` (one run) or ``stem#line``; ``where`` names the text in errors."""
    try:
        objs = [json.loads(text)]
        labels = [stem]
    except json.JSONDecodeError:
        lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip()]
        try:
            objs = [json.loads(ln) for _, ln in lines]
        except json.JSONDecodeError:
            raise RunFileError(f"{where}: not a run file: expected the JSON that 'plan --out' writes or "
                               f"'plan --json' lines", "not_a_run") from None
        labels = [stem if len(lines) == 1 else f"{stem}#{n}" for n, _ in lines]
    if not objs:
        raise RunFileError(f"{where}: not a run file: it is empty", "not_a_run")
    for obj in objs:
        if not _is_run(obj):
            have = ", ".join(sorted(obj)[:6]) if isinstance(obj, dict) else type(obj).__name__
            raise RunFileError(f"{where}: not a run file: expected a JSON object with "
                               f"{', '.join(_REQUIRED)} (docs/cli.md), got {have or 'an empty object'}",
                               "not_a_run")
    return list(zip(labels, objs))


def _run_files(spec: str) -> list[Path]:
    path = Path(spec)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise RunFileError(f"{spec}: no such file or folder (expected a run file, a run folder or a results folder)")
    for folder in (path, path / "runs"):
        files = sorted(folder.glob("*.json"))
        good = [f for f in files if _looks_like_run(f)]
        if good:
            return good
    raise RunFileError(f"{spec}: no run files in it or in its runs/ (write some with 'plan --out {spec}')")


def _looks_like_run(path: Path) -> bool:
    try:
        return _is_run(json.loads(path.read_text()))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False


def _scenario_for(record: dict, where: str, override: str | None, cache: dict[str, Scenario]) -> Scenario:
    """The run's scenario (see the module docstring), its geometry hash checked."""
    name = str(record["scenario"])
    recorded = record.get("scenario_path")
    if override is not None:
        spec = override
    elif recorded and Path(recorded).is_file():
        spec = recorded
    elif name in scenario_mod.shipped_names():
        spec = name
    else:
        gone = f"its file {recorded} is gone and " if recorded else ""
        raise RunFileError(f"{where}: scenario {name!r} not found ({gone}no shipped scenario has that name); "
                           f"give it with --scenario PATH", "unknown_scenario")
    if spec not in cache:
        cache[spec] = scenario_mod.load(spec)
    return _checked(record, cache[spec], where, "give the scenario it was planned on with --scenario PATH")


def _served_scenario(record: dict, where: str, served: dict[str, Scenario]) -> Scenario:
    """The served scenario of the run's recorded name, its geometry hash checked (``serve``)."""
    name = str(record["scenario"])
    if name not in served:
        raise RunFileError(f"{where}: scenario {name!r} is not served (served: {', '.join(served)}); "
                           f"serve it too: serve {' '.join([*served, name])}", "unknown_scenario")
    return _checked(record, served[name], where, "serve the scenario it was planned on")


def _checked(record: dict, sc: Scenario, where: str, fix: str) -> Scenario:
    """``sc``, if the run's recorded geometry hash (if any) is its."""
    digest = record.get("geometry")
    if digest is not None:
        have = SceneGeometry.from_scenario(sc).digest()
        if have != digest:
            raise RunFileError(f"{where}: scenario {str(record['scenario'])!r} ({sc.path}) changed since the run "
                               f"was planned (geometry hash {have[:12]} != the run's {str(digest)[:12]}); plan it "
                               f"again, or {fix}", "scenario_changed")
    return sc


def _cameras(record: dict, sc: Scenario, where: str) -> tuple[Camera, ...]:
    out = []
    for i, tr in enumerate(record["trajectories"]):
        if record["planner"] == "formation" and sc.formation is not None:
            base = sc.formation.camera
        elif i < sc.n_robots:
            base = sc.robots[i].camera
        else:
            raise RunFileError(f"{where}: trajectories[{i}]: the run has more robots than scenario "
                               f"{sc.name!r} ({sc.n_robots}); give the right one with --scenario PATH")
        out.append(replace(base, tilt=float(tr.get("tilt", base.tilt))))
    return tuple(out)


def run_from_record(record: dict, scenario: Scenario, label: str = "run", source: str = "") -> Run:
    """A :class:`Run` of a record and its (already checked) scenario, e.g. one just planned."""
    return _build(label, source or label, record, scenario, source or label)


def _make_run(label: str, source: str, record: dict, override: str | None, cache: dict[str, Scenario]) -> Run:
    where = source if label == Path(source).stem else f"{source} ({label})"
    return _build(label, source, record, _scenario_for(record, where, override, cache), where)


def _build(label: str, source: str, record: dict, sc: Scenario, where: str) -> Run:
    trajs = record["trajectories"]
    try:
        poses = np.array([t["poses"] for t in trajs], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise RunFileError(f"{where}: trajectories: expected per robot 'poses' of H x [x, y, z, yaw]") from None
    H = len(record["view_reward"])
    if poses.ndim != 3 or poses.shape[1:] != (H, 4) or H != sc.horizon or not np.isfinite(poses).all():
        raise RunFileError(f"{where}: trajectories: expected {len(trajs)} x {sc.horizon} poses of "
                           f"[x, y, z, yaw] (scenario {sc.name!r} has {sc.horizon} steps), got shape "
                           f"{'x'.join(map(str, poses.shape))}")
    cameras = _cameras(record, sc, where)
    if record["planner"] != "formation" and len(trajs) < sc.n_robots:
        sc = sc.with_robots(len(trajs))
    try:
        inside = "near-clip" if compat_flags(str(record.get("compat", "paper"))).inside_views else "blind"
    except ValueError:
        inside = "blind"
    names = tuple(str(t.get("name", f"robot{i}")) for i, t in enumerate(trajs))
    return Run(label, source, record, sc, poses, cameras, names, inside)


def load_runs(specs: list[str] | tuple[str, ...], scenario: str | os.PathLike | None = None) -> list[Run]:
    """Every run of ``specs`` (files or folders), checked, in order; all must show one scenario."""
    cache: dict[str, Scenario] = {}
    runs: list[Run] = []
    for spec in specs:
        for path in _run_files(str(spec)):
            for label, record in read_records(path):
                runs.append(_make_run(label, str(path), record, None if scenario is None else str(scenario), cache))
    _check_count(len(runs), "runs given; the viewer shows at most {limit} at once: name the run files you want "
                            "to compare")
    digests = {SceneGeometry.from_scenario(r.scenario).digest(): r for r in runs}
    if len(digests) > 1:
        a, b = list(digests.values())[:2]
        raise RunFileError(f"runs of different scenarios: {a.source} ({a.scenario.name}) and {b.source} "
                           f"({b.scenario.name}); one page shows one scenario: view them separately")
    return unique_labels(runs)


def load_served_runs(specs: list[str] | tuple[str, ...], served: dict[str, Scenario]) -> list[Run]:
    """Every run of ``specs`` (files or folders, as :func:`load_runs`), each checked against the
    served scenario of its recorded name (``serve --runs``); runs of several scenarios may mix."""
    runs = []
    for spec in specs:
        for path in _run_files(str(spec)):
            for label, record in read_records(path):
                where = str(path) if label == path.stem else f"{path} ({label})"
                runs.append(_build(label, str(path), record, _served_scenario(record, where, served), where))
    return runs


def document_runs(text: str, served: dict[str, Scenario], where: str = "the uploaded run") -> list[Run]:
    """The runs of a run document ``text`` (what ``plan --json`` prints, or a ``plan --out`` file),
    each checked against the served scenario of its recorded name and labelled with the stem
    ``plan --out`` would give it (``split-sequential-0``); ``where`` names the document in errors."""
    from ..runs.record import run_stem

    out = []
    records = parse_records(text, where, "upload")
    for n, (_, record) in enumerate(records):
        at = where if len(records) == 1 else f"{where} (run {n + 1})"
        sc = _served_scenario(record, at, served)
        label = run_stem(str(record["scenario"]), str(record["planner"]), record.get("start"),
                         str(record.get("compat", "paper")))
        out.append(_build(label, where, record, sc, at))
    return out


def _check_count(n: int, message: str) -> None:
    if n > MAX_RUNS:
        raise RunFileError(f"{n} " + message.format(limit=MAX_RUNS), "too_many")


def unique_labels(runs: list[Run], taken: tuple[str, ...] = ()) -> list[Run]:
    """``runs`` with labels unique among themselves and ``taken``: a second split-sequential-0
    becomes split-sequential-0 (2), in order."""
    seen: dict[str, int] = {}
    used = set(taken)
    out = []
    for r in runs:
        n = seen.get(r.label, 0) + 1
        label = r.label if n == 1 else f"{r.label} ({n})"
        while label in used:
            n += 1
            label = f"{r.label} ({n})"
        seen[r.label] = n
        used.add(label)
        out.append(r if label == r.label else replace(r, label=label))
    return out
