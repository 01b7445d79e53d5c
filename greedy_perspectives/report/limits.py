"""REPORT.md section "Who wins under equal limits" (issue 16, part 5), from the run files.

Columns (:data:`COLUMNS`): the formation as the paper (group ``main``: no motion model, no
collisions), the feasible formation (``formation-tracking``, group ``limits``) under the paper's
motion and under the fast variant (``limits-fast``), the sequential planner under the paper's
motion (``main``) and the fast one (``limits-fast``); all in paper mode
(:mod:`greedy_perspectives.runs.limits`). Each cell: mean ± population std of the per-robot view
reward over the starts, and the collisions summed over the runs (environment robot-steps in a
blocked cell; same-cell robot pairs).

One sentence per scenario says who wins and why, computed from the table's numbers by
:func:`verdict` (rules in its docstring), never written by hand. A second table gives what the
fast motion costs: mean states explored per robot and mean planning time, paper vs fast.
"""

from __future__ import annotations

from typing import Any

from .. import paper
from .data import NOT_RUN, Record, ReportData, mean_std, starts_note
from .tables import Table

__all__ = ["COLUMNS", "limits_table", "limits_cost_table", "verdict", "limits_section", "limits_markdown",
           "column_stats"]

#: (key, label, group, planner) of the table's columns, in order.
COLUMNS = (("formation", "Formation (as the paper)", "main", "formation"),
           ("feasible", "Feasible formation", "limits", "formation-tracking"),
           ("feasible-fast", "Feasible formation, fast motion", "limits-fast", "formation-tracking"),
           ("sequential", "Sequential, paper motion", "main", "sequential"),
           ("sequential-fast", "Sequential, fast motion", "limits-fast", "sequential"))
_NAMES = {"feasible": "the feasible formation", "feasible-fast": "the feasible formation with fast motion",
          "sequential": "sequential planning", "sequential-fast": "sequential planning with fast motion"}


def _runs(data: ReportData, s: str, group: str, planner: str) -> list[Record]:
    return data.get(group, s, planner, "paper")


def column_stats(data: ReportData, s: str) -> dict[str, dict[str, Any]]:
    """Per column key of scenario ``s``: ``mean``, ``std``, ``n`` (runs), ``env``, ``pairs``
    (collisions summed over the runs), ``flown`` and ``counted`` (robots, first run), ``lag`` (mean
    slot lag in m, feasible formation only), ``states`` (mean states explored per robot) and
    ``seconds`` (mean planning time); ``{}`` for a column with no runs."""
    out: dict[str, dict[str, Any]] = {}
    for key, _label, group, planner in COLUMNS:
        rs = _runs(data, s, group, planner)
        if not rs:
            out[key] = {}
            continue
        m, sd, n = mean_std(float(r["per_robot_view_reward"]) for r in rs)
        lags = [r["info"]["slot_lag_mean_m"] for r in rs if "slot_lag_mean_m" in r.get("info", {})]
        states = [sum(r["states_explored"]) / max(1, len(r["states_explored"])) for r in rs]
        out[key] = {"mean": m, "std": sd, "n": n, "env": sum(int(r["env_collisions"]) for r in rs),
                    "flown": int(rs[0].get("robots", 0)), "counted": int(rs[0].get("robots_counted", 0)),
                    "pairs": sum(int(r["inter_robot_collisions"]) for r in rs),
                    "lag": sum(lags) / len(lags) if lags else None, "states": sum(states) / len(states),
                    "seconds": sum(float(r["seconds"].get("total", 0.0)) for r in rs) / len(rs)}
    return out


def _cell(c: dict[str, Any]) -> list[str]:
    if not c:
        return [NOT_RUN]
    value = f"{c['mean']:.1f}" + ("" if c["n"] == 1 else f" ± {c['std']:.1f}") + starts_note(c["n"])
    lines = [value, f"collisions: {c['env']} env, {c['pairs']} pairs"]
    if c["lag"] is not None:
        lines.append(f"slot lag {c['lag']:.1f} m")
    return lines


def limits_table(data: ReportData) -> Table:
    """The "under equal limits" table: one row per paper scenario, one column per :data:`COLUMNS`."""
    rows = [[s.capitalize()] + [_cell(column_stats(data, s)[k]) for k, *_ in COLUMNS] for s in paper.SCENARIOS]
    return Table("limits", "Under equal limits (paper mode): per-robot view reward, mean ± std over the starts, "
                 "and the collisions summed over the runs (env: robot-steps in a blocked cell; pairs: robots "
                 "sharing a cell at a step). Fast motion: two cells per step in any direction.",
                 ["Test"] + [label for _, label, *_ in COLUMNS], rows)


def limits_cost_table(data: ReportData) -> Table:
    """What fast motion costs: mean states explored per robot and mean planning time per run."""
    rows = []
    for s in paper.SCENARIOS:
        st = column_stats(data, s)
        row = [s.capitalize()]
        for key in ("sequential", "sequential-fast"):
            c = st[key]
            row.append(NOT_RUN if not c else f"{c['states']:,.0f} states/robot, {c['seconds']:.2f} s")
        a, b = st["sequential"], st["sequential-fast"]
        row.append(NOT_RUN if not a or not b or not a["seconds"] else
                   f"×{b['states'] / a['states']:.2f} states, ×{b['seconds'] / a['seconds']:.2f} time")
        rows.append(row)
    return Table("limits_cost", "What fast motion costs the sequential planner: mean states explored per robot and "
                 "mean planning time per run (s; runs share the oracle's cache, so a fast run reuses the views the "
                 "paper-motion run rendered).",
                 ["Test", "Sequential, paper motion", "Sequential, fast motion", "fast / paper"], rows)


def verdict(s: str, st: dict[str, dict[str, Any]]) -> str:
    """One sentence: who wins scenario ``s`` and why, from :func:`column_stats`.

    Rules: the winner is the best mean of the collision-free columns (every column but the
    formation as the paper; ties: column order). Then, when the formation as the paper beats that
    winner, the sentence says by how much and which limits it leaves: always the motion model, the
    collisions when it has any, the extra robots when it flies more than are counted; otherwise by
    how much the winner beats it. Then why: how far the fast motion moves sequential planning
    (``sequential-fast / sequential``) and whether the feasible formation, flown under the paper's
    motion, reaches sequential planning (with its mean slot lag).
    """
    title = s.capitalize()
    feasible = {k: c for k, c in st.items() if k != "formation" and c}
    if not feasible:
        return f"**{title}:** {NOT_RUN}."
    win = max(feasible, key=lambda k: (feasible[k]["mean"], -list(st).index(k)))
    w = feasible[win]
    text = f"**{title}:** {_NAMES[win]} wins under equal limits ({w['mean']:.1f})"
    f = st.get("formation") or {}
    if f:
        gap = f["mean"] / w["mean"] - 1
        if gap > 0:
            why = ["it ignores the motion model"]
            if f["env"] or f["pairs"]:
                why.append(f"{f['env']} robot-steps in obstacles and {f['pairs']} same-cell pairs")
            if f["flown"] > f["counted"]:
                why.append(f"it flies {f['flown']} robots for the {f['counted']} counted")
            text += (f"; the formation as the paper scores {100 * gap:.1f}% more ({f['mean']:.1f}) only by leaving "
                     "the limits: " + "; ".join(why))
        else:
            text += f", {100 * -gap:.1f}% above even the formation as the paper ({f['mean']:.1f})"
    seq, fast = st.get("sequential") or {}, st.get("sequential-fast") or {}
    if seq and fast:
        text += f"; fast motion moves sequential planning by {100 * (fast['mean'] / seq['mean'] - 1):+.1f}%"
    ff = st.get("feasible") or {}
    if ff and seq:
        rel = ff["mean"] / seq["mean"] - 1
        text += (f", and the formation flown under the paper's motion ends {100 * rel:+.1f}% against sequential "
                 "planning" + ("" if ff["lag"] is None else f" (its robots lag their slots by {ff['lag']:.1f} m)"))
    return text + "."


def limits_section(data: ReportData) -> list[str]:
    """The section's lines: the table, one verdict per scenario, the cost table."""
    L = ["## Who wins under equal limits", "",
         "In paper mode the formation beats the sequential planner, but it ignores the motion model and all "
         "collisions. Here every plan but the first column keeps the same limits: the motion model (the paper's, or "
         "*fast*: two cells per step in any direction, as fast as the actors), the obstacles and the inter-robot "
         "constraint. The feasible formation flies the formation's slots with the scenario's own robots from the "
         "same starts (each robot steps to the valid state nearest its slot; `planner: formation-tracking`).", "",
         limits_table(data).markdown(), ""]
    L += ["- " + verdict(s, column_stats(data, s)) for s in paper.SCENARIOS]
    return L + ["", limits_cost_table(data).markdown(), ""]


def limits_markdown(data: ReportData, sweep_seconds: float | None = None) -> list[str]:
    """``LIMITS.md`` of ``study limits``: the section, and the sweep's wall time when given."""
    L = limits_section(data)
    if sweep_seconds is not None:
        L += [f"Sweep wall time: {sweep_seconds:.1f} s (runs already in the folder are not rerun)."]
    return L
