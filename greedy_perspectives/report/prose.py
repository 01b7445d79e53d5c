"""The report's computed prose: why our numbers differ from the published ones, and the notes
on the scaling runs. Every number in it comes from the run files and the scenario files.

:func:`deviation_text` is one numbered paragraph per systematic difference between the paper's
method and the authors' code (REFERENCE.md), each from its own small function, in the order of
:data:`DEVIATIONS`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import paper
from ..scenario import Scenario
from .data import NOT_RUN, ReportData, pct, scaling_rows

__all__ = ["deviation_text", "DEVIATIONS", "scaling_note", "scaling_consistency"]

Scenarios = dict[str, Scenario]


def _h_plus_1(data: ReportData, scenarios: Scenarios) -> str:
    fr = [abs(data.formation(s, "authors-code") / paper.TABLE_II[s].formation - 1)  # type: ignore[operator]
          for s in paper.SCENARIOS if data.formation(s, "authors-code") is not None]
    form_note = ("" if not fr else f" (the authors-code formation, averaged over H, is within {100 * max(fr):.1f}% "
                 "of the published formation values)")
    hs = ", ".join(f"{s.capitalize()} H={h}: ×{h / (h + 1):.4f} ({pct(h / (h + 1) - 1)})"
                   for s, h in ((s, scenarios[s].horizon) for s in paper.SCENARIOS if s in scenarios))
    return ("**H+1 averaging.** The authors' scripts take the mean of a per-step CSV column that has H+1 rows, "
            "the last one empty, so every sequential per-robot reward is scaled by H/(H+1): " + hs + ". "
            "The column *H+1 averaging* recomputes it from the paper-mode runs' `view_reward` lists; "
            "authors-code mode applies it to the sequential planners only" + form_note + ".")


def _formation(data: ReportData, scenarios: Scenarios) -> str:
    parts = []  # which groups the authors' formation optimised
    for s in paper.SCENARIOS:
        rs = data.main(s, "formation", "authors-code")
        if rs and isinstance(rs[0].get("info", {}).get("orientations"), list):
            o = np.asarray(rs[0]["info"]["orientations"])
            if o.ndim == 2:
                fixed = [g for g in range(o.shape[1]) if len(set(o[:, g].tolist())) == 1 and o[0, g] == 0]
                parts.append(f"{s.capitalize()}: groups {fixed} of {o.shape[1]} never leave orientation 0"
                             if fixed else f"{s.capitalize()}: every group rotates")
    return ("**Formation.** The authors' formation picks each step's orientation by the plain sum of the "
            "densities (no square root) seen by the first actor's group only (a loop bound bug), and the other "
            "groups keep orientation 0. From the authors-code formation runs: " +
            ("; ".join(parts) if parts else NOT_RUN) + ". Columns *Formation, paper / authors*.")


def _camera_cache(data: ReportData, scenarios: Scenarios) -> str:
    tilts = "; ".join(f"{s.capitalize()} " + ", ".join(f"{r.camera.tilt:g}" for r in scenarios[s].robots[:4])
                      + (", ..." if scenarios[s].n_robots > 4 else "") for s in paper.SCENARIOS if s in scenarios)
    return ("**Camera cache keyed by state.** The authors cache views by state only, so the first robot to "
            "explore a state fixes the camera (tilt) its view was rendered with for every later robot. The "
            "shipped tilts per robot are " + tilts + " (rad from straight down). Column *state-keyed camera "
            "cache (as reported)*: the authors-camera runs' own numbers, which (like the authors') score each "
            "robot with the densities of the camera the cache reused; *same plans, own cameras*: those "
            "trajectories re-scored with every robot's real camera, i.e. what the drones would actually see.")


def _anti_diagonal(data: ReportData, group: str, compat: str) -> tuple[int, int]:
    """Anti-diagonal moves ((1, -1), (-1, 1)) and all moves of the Sequential runs of ``(group, compat)``."""
    n_anti = n_all = 0
    for s in paper.SCENARIOS:
        for r in data.get(group, s, "sequential", compat):
            for tr in r["trajectories"]:
                st = np.asarray(tr.get("states", []))
                if st.ndim == 2 and len(st) > 1:
                    d = np.diff(st[:, :2], axis=0)
                    n_anti += int(((d[:, 0] + d[:, 1] == 0) & (d[:, 0] != 0)).sum())
                    n_all += len(d)
    return n_anti, n_all


def _stationary(data: ReportData, scenarios: Scenarios) -> str:
    a1, n1 = _anti_diagonal(data, "quirks", "authors-stationary")
    a0, n0 = _anti_diagonal(data, "main", "paper")
    moves = (f"anti-diagonal moves are {a1} of {n1} steps ({100 * a1 / n1:.1f}%) in the authors-stationary runs "
             f"and {a0} of {n0} ({100 * a0 / n0:.1f}%) in paper mode" if n1 and n0 else NOT_RUN)
    return ("**Stationary reward bug.** The code pays the stationary reward when `dx + dy == 0`, which also "
            "rewards the anti-diagonal moves (1,−1) and (−1,1) (and never checks the rotation). Measured: " +
            moves + ". Column *stationary dx+dy==0* (authors-stationary runs).")


def _velocities(data: ReportData, scenarios: Scenarios) -> str:
    acts = []
    for s in paper.SCENARIOS:
        if s in scenarios:
            m = scenarios[s].motion
            acts.append(f"{s.capitalize()} {len(m.translations(scenarios[s].world.grid_size))} moves × "
                        f"{len(m.heading_changes())} heading changes")
    return ("**Velocities not used.** The velocity bounds in the authors' yaml files are not used by their "
            "code; converted to a distance per step they would not allow a single grid cell of motion "
            "(REFERENCE.md). The code, and both our modes, use the 9 neighbouring cells and ±1 heading step: " +
            ", ".join(acts) + ". Not isolated: no run toggles it (the robots could not move).")


def _inside(data: ReportData, scenarios: Scenarios) -> str:
    inside = []
    for s in paper.SCENARIOS:
        rs = data.get("quirks", s, "formation", "authors-inside")
        base = data.formation(s, "paper")
        if rs and base is not None:
            inside.append(f"{s.capitalize()} {pct(rs[0]['per_robot_view_reward'] / base - 1)}")
    return ("**Cameras inside obstacles.** The formation ignores collisions, so some of its cameras sit inside "
            "obstacles (the environment collisions in the formation table). A plain OpenGL render, like the "
            "authors', then shows what the near plane's window in the obstacle's faces lets through; ours says "
            "such a camera sees nothing (both paths, `inside=\"blind\"`), and authors-code mode switches to the "
            "authors' behaviour (`inside=\"near-clip\"`). Effect on the paper-mode formation: " +
            (", ".join(inside) if inside else NOT_RUN) + " (table below, column *view from inside obstacles*).")


def _start_cells(data: ReportData, scenarios: Scenarios) -> str:
    eff = []
    for s in paper.SCENARIOS:  # paired by start: the quirk runs against the paper-mode runs of the same starts
        base = {r["start"]: r["per_robot_view_reward"] for r in data.main(s, "sequential", "paper")}
        pairs = [(r["per_robot_view_reward"], base[r["start"]])
                 for r in data.get("quirks", s, "sequential", "authors-start-cells") if r["start"] in base]
        if pairs:
            a, b = sum(p[0] for p in pairs), sum(p[1] for p in pairs)
            changed = sum(p[0] != p[1] for p in pairs)
            eff.append(f"{s.capitalize()} {pct(a / b - 1)} ({changed} of {len(pairs)} starts change)")
    return ("**Start cells reserved at every step.** With inter-robot constraints the authors' code forbids every "
            "other robot's start cell at every time step; the paper only filters the states that collide with the "
            "fixed trajectories of the robots planned before. Paper mode applies the paper's rule (a robot left "
            "with no collision-free trajectory gets its start cell protected, see `planners/sequential.py`); "
            "compat flag `authors-start-cells` (part of authors-code) restores the authors' rule. Effect on the "
            "Sequential planner: " + (", ".join(eff) if eff else NOT_RUN) +
            " (column *start cells reserved at every step*).")


#: The numbered paragraphs of "Why our numbers differ", in order.
DEVIATIONS: tuple[Callable[[ReportData, Scenarios], str], ...] = (
    _h_plus_1, _formation, _camera_cache, _stationary, _velocities, _inside, _start_cells)


def deviation_text(data: ReportData, scenarios: Scenarios) -> list[str]:
    """The systematic differences from the published numbers, with what the run files say: one
    Markdown list item ``"1. ..."`` per entry of :data:`DEVIATIONS`."""
    return [f"{i}. {fn(data, scenarios)}" for i, fn in enumerate(DEVIATIONS, 1)]


def scaling_consistency(data: ReportData) -> str:
    """Sanity check: a scaling run with the scenario's full team must equal the main paper-mode
    Sequential run of the same start (same planner, same robots; only the cache differs)."""
    name = data.scaling_scenario
    full = {r["start"]: r for r in data.main(name, "sequential", "paper")} if name else {}
    pairs, scale = [], 1.0
    for rs in data.scaling_runs.values():
        for r in rs:
            m = full.get(r["start"])
            if m is not None and r["robots"] == m["robots"]:
                pairs.append(abs(float(r["per_robot_view_reward"]) - float(m["per_robot_view_reward"])))
                scale = max(scale, abs(float(m["per_robot_view_reward"])))
    if not pairs:
        return ""
    worst = max(pairs)
    verdict = "consistent" if worst <= 1e-6 * scale else "**inconsistent**"
    return (f" Consistency check: the {len(pairs)} scaling runs with the full team and the main paper-mode Sequential "
            f"runs of the same starts differ by at most {worst:.3g} in per-robot view reward ({verdict}).")


def scaling_note(data: ReportData) -> str:
    """What the scaling table's times mean, the spread of the time per rendered view, and
    :func:`scaling_consistency`; empty without scaling runs."""
    rows = scaling_rows(data)
    if not rows:
        return ""
    per_view = [r["render_mean"] / r["views_mean"] * 1e6 for r in rows if r["views_mean"]]
    rng = f"{min(per_view):.0f}–{max(per_view):.0f} µs" if per_view else NOT_RUN
    return ("Every scaling run starts from an empty oracle cache, so its time includes rendering every view it "
            "needs (*views rendered* = cache misses; robots 1.. share cameras by tilt, so later robots reuse "
            "earlier robots' views). The wall-clock times are noisy: the sweep ran two worker processes on a "
            f"shared machine and the mean time per rendered view varied over {rng} between team sizes; the "
            "number of views rendered is the deterministic part of the cost." + _derived_note(data)
            + scaling_consistency(data))


def _derived_note(data: ReportData) -> str:
    """How the runs of fewer robots were made, when some were taken from a run of all of them."""
    derived = {r["derived_from"] for rs in data.scaling_runs.values() for r in rs if r.get("derived_from")}
    if not derived:
        return ""
    return (f" The runs of fewer robots were taken from {len(derived)} run(s) of the whole team (one per start; "
            "their files say `derived_from`): a robot's plan never depends on the robots planned after it, so the "
            "first n robots' plans are the n-robot run's, and each team size is timed up to its last robot from the "
            "same cold start.")
