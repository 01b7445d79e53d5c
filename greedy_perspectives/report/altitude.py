"""The REPORT.md section of the altitude study (:mod:`greedy_perspectives.runs.study_altitude`).

:func:`altitude_section` reads ``<out>/altitude/runs`` (the study's runs, written by ``reproduce``
or ``study altitude``), makes the figure (``figures/altitude.png`` under ``out``) and returns the
Markdown lines: the table, the figure and sentences generated from the numbers (where choosing
the altitude pays, where the robots fly, and what it costs). Without runs it says so.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..runs.study_altitude import ALTITUDES, FIXED_ALTITUDE, PAYS_PCT, altitude_rows

__all__ = ["altitude_section", "altitude_table", "altitude_prose", "ALTITUDE_FOLDER"]

ALTITUDE_FOLDER = "altitude"  # under a results folder: the study's runs, scenarios and figure


def _z(levels: tuple[float, ...] = ALTITUDES) -> str:
    return "/".join(f"{z:g}" for z in levels)


def _rendered(r: dict[str, Any]) -> str:
    """Views the altitude runs rendered (mean), and the ratio to the fixed runs' where they rendered any."""
    n = f"{r['altitudes_rendered']:,.0f}"
    return n if math.isnan(r["rendered_ratio"]) else f"{n} (x{r['rendered_ratio']:.2f})"


def altitude_table(rows: list[dict[str, Any]]) -> list[str]:
    """The Markdown table: one row per scenario."""
    head = (f"| Test | starts | fixed {FIXED_ALTITUDE:g} m | altitudes {_z()} m | gain | starts > {PAYS_PCT:g}% | "
            f"steps at {_z()} m | top level over cells >= {FIXED_ALTITUDE:g} m | states | views rendered | "
            f"build+solve | plan time |")
    lines = [head, "|" + " --- |" * 2 + " ---: |" * 10]
    for r in rows:
        share = "/".join(f"{100 * s:.0f}%" for s in r["level_share"])
        over = "-" if math.isnan(r["top_over_blocked"]) else f"{100 * r['top_over_blocked']:.0f}%"
        lines.append(f"| {r['scenario'].capitalize()} | {len(r['starts'])} | {r['fixed']:.1f} | {r['altitudes']:.1f} | "
                     f"{r['gain_pct']:+.1f}% | {r['pays']}/{len(r['starts'])} | {share} | {over} | "
                     f"x{r['states_ratio']:.2f} | {_rendered(r)} | x{r['solve_ratio']:.2f} | "
                     f"{r['fixed_seconds']:.1f} -> {r['altitudes_seconds']:.1f} s (x{r['time_ratio']:.2f}) |")
    return lines


def altitude_prose(rows: list[dict[str, Any]]) -> list[str]:
    """Sentences generated from the table's numbers: where altitude pays, where the robots fly,
    what it costs."""
    if not rows:
        return []
    by_gain = sorted(rows, key=lambda r: -r["gain_pct"])
    best, worst = by_gain[0], by_gain[-1]
    n_pos = sum(r["gain_pct"] > PAYS_PCT for r in rows)
    least = "" if len(rows) == 1 else (f", least in {worst['scenario'].capitalize()} ({worst['gain_pct']:+.1f}%, "
                                       f"{worst['pays']} of {len(worst['starts'])} starts)")
    L = [f"- **Where it pays.** Choosing the altitude raises the per-robot view reward by more than {PAYS_PCT:g}% "
         f"in {n_pos} of {len(rows)} scenarios; most in {best['scenario'].capitalize()} ({best['gain_pct']:+.1f}%, "
         f"{best['pays']} of {len(best['starts'])} starts){least}."]
    share = np.mean([r["level_share"] for r in rows], axis=0)
    L.append("- **Where the robots fly.** Over all scenarios (mean of the per-scenario shares) "
             + ", ".join(f"{100 * s:.0f}% of robot-steps at {z:g} m" for s, z in zip(share, ALTITUDES)) + ".")
    over = [r for r in rows if not math.isnan(r["top_over_blocked"]) and r["top_over_blocked"] > 0]
    if over:
        L.append(f"- **Over tall obstacles.** Of the steps at {ALTITUDES[-1]:g} m, "
                 + "; ".join(f"{r['scenario'].capitalize()} {100 * r['top_over_blocked']:.0f}%" for r in over)
                 + f" are over cells at least {FIXED_ALTITUDE:g} m high, which the fixed-altitude robots must "
                 f"fly around.")
    else:
        L.append(f"- **Over tall obstacles.** No step at {ALTITUDES[-1]:g} m is over a cell that blocks "
                 f"{FIXED_ALTITUDE:g} m: the gain is not from crossing obstacles.")
    d = np.array([r["dist_by_level"] for r in rows], dtype=np.float64)  # (scenarios, levels)
    low, high = np.nanmean(d[:, 0]), np.nanmean(d[:, -1])
    if np.isfinite(low) and np.isfinite(high):
        closer = "closer to" if low < high else "no closer to"
        L.append(f"- **Close to actors.** At {ALTITUDES[0]:g} m the robots are {closer} the actors than at "
                 f"{ALTITUDES[-1]:g} m: mean horizontal distance to the nearest actor {low:.1f} m against "
                 f"{high:.1f} m (mean over scenarios).")
    rendered = [r["rendered_ratio"] for r in rows if not math.isnan(r["rendered_ratio"])]
    views = (f"x{np.mean(rendered):.2f} the views rendered" if rendered else
             "views to render that the fixed runs did not need (they rendered none: their views were cached)")
    L.append(f"- **What it costs.** The MDP has x{np.mean([r['states_ratio'] for r in rows]):.2f} the states "
             f"(mean over scenarios; {len(ALTITUDES)} levels), {views}, "
             f"x{np.mean([r['solve_ratio'] for r in rows]):.2f} the build + solve time and "
             f"x{np.mean([r['time_ratio'] for r in rows]):.2f} the plan time (times as measured in the sweep, "
             f"with the oracle cache as it was: the state and render counts are the cache-independent cost).")
    coll = sum(r["altitudes_collisions"] for r in rows)
    L.append(f"- Collisions (environment and inter-robot, cell at any level) with altitudes: {coll}.")
    return L


def altitude_section(out: str | os.PathLike, figures: bool = True, base: str | os.PathLike | None = None) -> list[str]:
    """The section's Markdown lines from ``<out>/altitude/runs``; the figure goes to
    ``<out>/figures/altitude.png`` (``figures``), linked relative to ``base`` (default ``out``:
    where the Markdown is written)."""
    out = Path(out)
    base = out if base is None else Path(base)
    L = [f"## Altitude as a decision (issue 16): altitudes {_z()} m against fixed {FIXED_ALTITUDE:g} m", ""]
    rows = altitude_rows(out / ALTITUDE_FOLDER)
    if not rows:
        return L + ["Not run (`reproduce --no-altitude`, or run `greedy-perspectives study altitude`).", ""]
    L += [f"Sequential planner (inter-robot constraints on, paper mode) on each scenario as shipped (fixed "
          f"{FIXED_ALTITUDE:g} m) and with `motion.altitudes: [{', '.join(f'{z:g}' for z in ALTITUDES)}]`, "
          f"`max_climb: 1`, `inter_robot: cell` (a robot's cell is closed to the others at every level); starts "
          f"at 5 m start at the middle level. Per-robot view reward: mean over the starts; cost columns: the "
          f"altitude runs' mean over the fixed runs' mean.", ""]
    L += altitude_table(rows) + [""] + altitude_prose(rows) + [""]
    if figures:
        from ..figures.altitude import altitude_figure

        try:
            path = altitude_figure(rows, out / "figures" / "altitude.png")
            L += [f"![altitude]({Path(os.path.relpath(path, base)).as_posix()})", "",
                  "*Left: per-robot view reward, fixed altitude and chosen (label: the gain). Right: share of the "
                  "robot-steps at each altitude when it is chosen.*", ""]
        except Exception as exc:  # a figure must not lose the report
            L += [f"*Altitude figure* — failed: {exc}.", ""]
    return L


def altitude_study(out: str | os.PathLike, names: list[str] | None = None, starts: list[int] | None = None,
                   fresh_cache: bool = False, figures: bool = True, **sweep_options: Any) -> tuple[Any, Path]:
    """``study altitude``: run the study's sweep into ``<out>/altitude`` (resumable; a later
    ``reproduce --out <out>`` reuses its runs) and write its section to
    ``<out>/altitude/ALTITUDE.md``; returns the sweep's report and that path."""
    from ..files import write_text_atomic
    from ..runs.study_altitude import altitude_sweep

    out = Path(out)
    report = altitude_sweep(out / ALTITUDE_FOLDER, names, starts, fresh_cache, **sweep_options)
    path = out / ALTITUDE_FOLDER / "ALTITUDE.md"
    write_text_atomic(path, "\n".join(altitude_section(out, figures, path.parent)).rstrip() + "\n")
    return report, path
