"""REPORT.md section "Receding-horizon replanning on predicted motion" (issue 15), from the files
the study wrote (:func:`greedy_perspectives.runs.study_receding.receding_study`,
``<out>/receding``): the fraction table, the figure, the latency and collision table, the
predictors' own error, and sentences generated from those numbers. A missing or unreadable
``study.json`` makes the section say "not run".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..runs.study_receding import ERROR_AHEAD, config_label, table_markdown
from ..scenario import PAPER_SCENARIOS
from .data import NOT_RUN, load_study

__all__ = ["receding_section", "RECEDING_FOLDER"]

#: The study's folder under the results folder.
RECEDING_FOLDER = "receding"


def _cell(summary: list[dict[str, Any]], name: str, predictor: str, window: int | None,
          noise: float = 0.0) -> dict[str, Any] | None:
    return next((r for r in summary if (r["scenario"], r["predictor"], r["window"], r["noise"]) ==
                 (name, predictor, window, noise)), None)


def _metres(pair: list[float | None] | None) -> str:
    """``0.52 / 1.90``: a prediction error pair, ``-`` for a missing value."""
    return " / ".join("-" if v is None else f"{v:.2f}" for v in (pair or [None, None]))


def _latency_table(obj: dict[str, Any]) -> list[str]:
    """Per scenario: robots, replan latency at W = 8 (constant velocity) and W = H, views rendered
    per replan, collisions over every run, the predictors' error."""
    s = obj["summary"]
    lines = [f"| Test | robots | W=8 p50 / p95 (s) | W=H p50 / p95 (s) | views rendered per replan (W=8) | "
             f"collisions (all runs) | constant-velocity error 1 / {ERROR_AHEAD} steps ahead (m) | "
             f"noisy 0.5 m error 1 / {ERROR_AHEAD} (m) |", "| --- |" + " ---: |" * 7]
    for st in obj["studies"]:
        n = st["scenario"]
        w8, wh = _cell(s, n, "constant-velocity", 8), _cell(s, n, "constant-velocity", None)
        if w8 is None or wh is None:
            continue
        coll = sum(r["collisions"] for r in s if r["scenario"] == n)
        cv, no = st["prediction_error"].get("constant-velocity"), st["prediction_error"].get("noisy 0.5 m")
        lines.append(f"| {n.capitalize()} | {st.get('robots', '-')} | {w8['p50']:.2f} / {w8['p95']:.2f} | "
                     f"{wh['p50']:.2f} / {wh['p95']:.2f} | {w8['rendered']:,.0f} | {coll} | "
                     f"{_metres(cv)} | {_metres(no)} |")
    return lines


def _mean(summary: list[dict[str, Any]], predictor: str, window: int | None, noise: float = 0.0) -> float:
    q = [r["mean"] for r in summary if (r["predictor"], r["window"], r["noise"]) == (predictor, window, noise)]
    return float(np.mean(q)) if q else float("nan")


def _prose(obj: dict[str, Any]) -> list[str]:
    """The answer in words, every number from the study."""
    s = obj["summary"]
    cv8, cvh, sc8, sch = (_mean(s, "constant-velocity", 8), _mean(s, "constant-velocity", None),
                          _mean(s, "scripted", 8), _mean(s, "scripted", None))
    cv_rows = sorted((r for r in s if r["predictor"] == "constant-velocity" and r["window"] == 8),
                     key=lambda r: r["mean"])
    err = {st["scenario"]: st["prediction_error"]["constant-velocity"] for st in obj["studies"]}
    worst, best = cv_rows[0], cv_rows[-1]
    noisy = ", ".join(f"{_mean(s, 'noisy', 8, z):.3f} at {z:g} m" for z in (0.25, 0.5, 1.0))
    coll = sum(r["collisions"] for r in s)
    am = [st["actor_motion"] for st in obj["studies"]]
    motion = {"mean": float(np.mean([m["mean_step_m"] for m in am])), "max": max(m["max_step_m"] for m in am),
              "turns": float(np.mean([m["turn_share"] for m in am]))}
    no5 = float(np.mean([st["prediction_error"]["noisy 0.5 m"][0] for st in obj["studies"]]))
    cv1 = float(np.mean([e[0] for e in err.values()]))
    shaky = min((r for r in s if r["predictor"] == "noisy" and r["noise"] == 1.0), key=lambda r: r["mean"])
    sc2, sc4 = _mean(s, "scripted", 2), _mean(s, "scripted", 4)
    over = [r for r in s if r["mean"] > 1.0]
    listed = ", ".join(f"{r['scenario'].capitalize()} {config_label(r['predictor'], r['window'], r['noise'])} "
                       f"{r['mean']:.3f}" for r in over)
    above = f" Above 1 ({listed}): replanning can beat the offline plan, which is greedy, not optimal." if over else ""
    cause = ("most of the loss is the prediction, not the window" if sc8 - cv8 > 1 - sc8 else
             "the window costs as much as the prediction")
    order = [r["scenario"] for r in cv_rows]
    by_err = sorted(err, key=lambda n: -err[n][0])
    follows = ("the scenarios lose in the order of that error" if order == by_err else
               "the loss does not follow that error alone (" + ", ".join(
                   f"{n.capitalize()} {r['mean']:.3f} at {err[n][0]:.2f} m" for n, r in
                   ((r["scenario"], r) for r in cv_rows)) + "): occluders and how far apart the actors go matter too")
    L = [f"- **The cost of not knowing the future.** Replanning every step on constant-velocity predictions "
         f"keeps {cv8:.3f} of the offline known-trajectory view reward at W = 8 and {cvh:.3f} at W = H (mean over "
         f"scenarios); with the true future (scripted) the same replanning keeps {sc8:.3f} at W = 8 and "
         f"{sch:.3f} at W = H, where it is the offline plan exactly: {cause}.",
         f"- **The window, with the true future.** W = 2 keeps {sc2:.3f}, W = 4 {sc4:.3f}, W = 8 {sc8:.3f}: planning "
         "only a few steps ahead, the robots cannot see where the actors go next and move there later." + above,
         f"- **Where.** Most is lost in {worst['scenario'].capitalize()} ({worst['mean']:.3f} at W = 8; "
         f"constant-velocity error {err[worst['scenario']][0]:.2f} m one step ahead), least in "
         f"{best['scenario'].capitalize()} ({best['mean']:.3f}; {err[best['scenario']][0]:.2f} m); {follows}. "
         f"Why constant velocity is far off: the paper's hand-made actors move {motion['mean']:.2f} m per 0.3 s "
         f"step on average (up to {motion['max']:.1f} m) and turn by more than 45 degrees on "
         f"{100 * motion['turns']:.0f}% of their steps, so extrapolating the last step misses the turns, and a "
         "robot placed for a predicted pose loses the view; at k = 0 (one observation) the actors are predicted "
         "to stand still.",
         f"- **A better predictor would pay.** The true future with Gaussian position noise (W = 8; sigma times "
         f"sqrt(steps ahead)) keeps {noisy}; the noisy predictor at 0.5 m is {no5:.2f} m off one step ahead "
         f"on average against constant velocity's {cv1:.2f} m. The most sensitive to noise is "
         f"{shaky['scenario'].capitalize()} ({shaky['mean']:.3f} at 1 m).",
         f"- **Collisions.** {coll} environment or inter-robot collisions over all runs (the constraints hold "
         "in every window)."]
    return L


def receding_section(out: Path | None) -> list[str]:
    """The section's lines (``out``: the results folder; None or no study: "not run")."""
    L = ["## Receding-horizon replanning on predicted motion", ""]
    obj = load_study(out, RECEDING_FOLDER, "summary", "studies")
    if obj is None:
        return L + [f"Receding study: {NOT_RUN} (`reproduce` without `--no-receding`, or `greedy-perspectives study "
                    "receding --out <this folder>/receding`).", ""]
    ks = obj["starts"]
    L += [f"The paper plans offline with known actor trajectories. Here the robots replan at every step "
          f"(`--planner receding`, K = 1) knowing the actors only up to that step: a predictor gives their "
          f"poses for the next W steps, sequential greedy planning (inter-robot constraints on) plans the window "
          f"from the robots' current states, the robots execute one step. Every run is scored on the **true** "
          f"trajectories. Fraction = view reward over the offline sequential plan's on the same start (mean over "
          f"{len(ks)} starts, {', '.join(map(str, ks))}; min in brackets). Noise seed {obj.get('seed')}.", "",
          table_markdown(obj["summary"])]
    names = {st["scenario"] for st in obj["studies"]}
    if len(ks) < 10 or not set(PAPER_SCENARIOS) <= names:
        L += [f"This is the part of the study `reproduce` runs within its time budget ({len(names)} scenarios x "
              f"{len(ks)} starts); `greedy-perspectives study receding --out <this folder>/receding` runs the five "
              "paper scenarios x 10 starts (about 13 min on 2 cores), and this section then shows that.", ""]
    L += _prose(obj) + [""]
    if (Path(out) / RECEDING_FOLDER / "fraction.png").is_file():  # type: ignore[arg-type]  # obj came from out
        L += [f"![receding fraction]({RECEDING_FOLDER}/fraction.png)", "",
              "*Left: fraction of the offline view reward against the window, scripted (solid) and constant "
              "velocity (dashed). Right: the noisy predictor at W = 8 against sigma (0: scripted).*", ""]
    L += ["Latency per replan as measured in the study (one oracle per scenario: predicted poses recur "
          "across starts and windows, so the first start of a configuration renders views the later ones reuse; "
          "p50 is the median over starts, p95 the highest, usually the first start's; `bench replan` gives the "
          "cold figures), and the predictors' mean position error:", ""]
    L += _latency_table(obj) + ["", f"Cost: {obj.get('seconds', float('nan')):.1f} s for the study.", ""]
    return L
