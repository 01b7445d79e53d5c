"""What a sweep runs: :class:`Task` (one run, by scenario spec), the task lists of ``sweep`` and
``reproduce``, and which of them are still to do (resume).

A task names its scenario as given (a shipped name or a path); its run's file stem uses the
scenario's own name (:func:`load_name`). A run is done when ``<out>/runs/<stem>.json`` exists.
Task lists are deterministic: scenarios in the given order, then planners, compats, starts.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..scenario import load
from ..scenario.catalog import PAPER_SCENARIOS
from .record import check_same_scenario, run_dir, run_stem, scenario_digest
from .variants import motion_variant

__all__ = ["Task", "make_tasks", "reproduce_tasks", "scaling_tasks", "pending", "load_name", "PAPER_SCENARIOS"]

@dataclass(frozen=True)
class Task:
    """One run of a sweep. ``robots``: plan with the scenario's first k robots only (the scaling
    experiment); ``fresh_cache``: plan with an empty in-memory oracle cache and no disk cache,
    so the run's time includes all its rendering (as each of the paper's runs did); ``motion``: a
    motion variant of the scenario (:data:`~.variants.MOTION_VARIANTS`; ``paper``: as written; any
    other adds ``-motion-<name>`` to the stem); ``prefixes``: also write the runs of the first
    1 .. robots - 1 robots, taken from this one (a sequential run in index order:
    :func:`~greedy_perspectives.planners.sequential.first_robots`, each with its own stem), before
    this run's own files, so the task is done when its own JSON exists."""

    scenario: str  # a shipped name or a path, as given
    planner: str
    start: int | None
    compat: str = "paper"
    robots: int | None = None
    fresh_cache: bool = False
    group: str = "main"  # which part of an experiment the run belongs to (for reports)
    motion: str = "paper"
    prefixes: bool = False

    def stem(self, scenario_name: str) -> str:
        """The run's file stem, given the scenario's own name."""
        s = run_stem(scenario_name, self.planner, self.start, self.compat, self.robots)
        return s if self.motion == "paper" else f"{s}-motion-{self.motion}"


def load_name(spec: str) -> str:
    """The name of the scenario ``spec`` (a shipped name or a path) names."""
    return load(spec).name


def make_tasks(scenarios: list[str], planners: list[str], starts: list[int] | None = None,
               compats: tuple[str, ...] = ("paper",), group: str = "main") -> list[Task]:
    """The cross product scenarios x planners x compats x starts (formation: one run per compat);
    ``starts`` None is every start of each scenario, else those that exist in it."""
    tasks = []
    for name in scenarios:
        sc = load(name)
        ks = list(range(sc.n_starts)) if starts is None else [k for k in starts if 0 <= k < sc.n_starts]
        for planner in planners:
            for compat in compats:
                if planner == "formation":
                    tasks.append(Task(name, planner, None, compat, group=group))
                else:
                    tasks.extend(Task(name, planner, k, compat, group=group) for k in ks)
    return tasks


def reproduce_tasks(only: list[str] | None = None, starts: list[int] | None = None,
                    scaling: bool = True) -> list[Task]:
    """The paper's experiments (section "Experiments") as one list of runs:

    - ``main``: sequential and sequential without inter-robot constraints on all 10 starts, and the
      formation, each in ``paper`` mode (our headline) and ``authors-code`` mode (their numbers);
    - ``quirks``: the sequential planner with one of the authors' deviations switched on alone
      (stationary rule, state-keyed camera cache, start cells reserved at every step), and the
      formation with one of its two (the first-group plain-sum criterion, the renderer's view from
      inside an obstacle), to measure each one's effect;
    - ``round-robin``: 5 rounds on Split and Corridor (an extra row);
    - ``scaling``: Large with its first 1..18 robots, sequential, every run with a fresh in-memory
      cache so its time includes its rendering (paper Fig. "scale").
    """
    names = [n for n in PAPER_SCENARIOS if only is None or n in only]
    tasks = make_tasks(names, ["sequential", "nocol", "formation"], starts, ("paper", "authors-code"), "main")
    tasks += make_tasks(names, ["sequential"], starts, ("authors-stationary", "authors-camera", "authors-start-cells"),
                        "quirks")
    tasks += make_tasks(names, ["formation"], starts, ("authors-formation", "authors-inside"), "quirks")
    tasks += make_tasks([n for n in ("split", "corridor") if n in names], ["round-robin"], starts, ("paper",),
                        "round-robin")
    if scaling and "large" in names:
        tasks += scaling_tasks("large", starts)
    return tasks


def scaling_tasks(spec: str, starts: list[int] | None = None) -> list[Task]:
    """The scaling experiment on scenario ``spec``: sequential with its first 1 .. N robots on
    each of ``starts`` (None: all), each with a fresh cache so its time includes its rendering.
    One task per start plans all N robots and writes the N runs (``prefixes``: robot ``i``'s plan
    never depends on later robots, so the first n of the N are the n-robot run, timed up to robot
    n - 1 from the same cold start)."""
    sc = load(spec)
    ks = range(sc.n_starts) if starts is None else [k for k in starts if 0 <= k < sc.n_starts]
    return [Task(spec, "sequential", k, "paper", robots=sc.n_robots, fresh_cache=True, group="scaling",
                 prefixes=True) for k in ks]


def pending(tasks: list[Task], out: str | os.PathLike[str], force: bool = False) -> tuple[list[Task], list[str]]:
    """Tasks still to run (a run is done when its JSON exists) and the stems already done. A run
    file of another scenario with the same name raises :class:`~.inputs.InputError`
    (:func:`~.record.check_same_scenario`), with ``force`` too: it would be overwritten."""
    names: dict[tuple[str, str], tuple[str, str]] = {}
    todo, done = [], []
    folder = run_dir(out)
    for t in tasks:
        if (t.scenario, t.motion) not in names:
            sc = motion_variant(load(t.scenario), t.motion)
            names[(t.scenario, t.motion)] = (sc.name, scenario_digest(sc))
        name, digest = names[(t.scenario, t.motion)]
        stem = t.stem(name)
        if check_same_scenario(folder, stem, digest, t.scenario) and not force:
            done.append(stem)
        else:
            todo.append(t)
    return todo, done
