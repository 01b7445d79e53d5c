"""The reproduction report: ``REPORT.md``, LaTeX tables and figures from a results folder.

:func:`write_report` reads the run files a sweep wrote under ``<out>/runs`` (see
:func:`greedy_perspectives.experiments.reproduce_tasks` for the experiment groups) and writes

- ``<out>/REPORT.md``: how it was produced, Table I (scenarios), Table II in the paper's layout in
  ``authors-code`` mode (the authors' code, quirks included: what matching the published numbers
  looks like) and in ``paper`` mode (the paper's method: our headline), the paper's claims as a
  checklist, the systematic differences from the published numbers with each isolated effect
  measured, timing and scaling, and the figures;
- ``<out>/tables/*.tex``: the same tables as LaTeX ``tabular`` environments;
- ``<out>/figures/*.png`` and ``*.gif`` (unless ``figures=False``).

Every number is computed from the run files (and the scenario files), except the published ones,
which come from :mod:`greedy_perspectives.paper`. Given identical run files the tables are
identical: the date, machine and wall time appear in the header only. Missing runs (a partial
sweep) leave their cells as "not run".
"""

from __future__ import annotations

import datetime
import math
import os
import platform
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from . import __version__, paper
from .experiments import load_runs
from .files import write_text_atomic

__all__ = ["write_report", "Table", "ReportData", "table_ii", "claims", "HEADER_END", "NOT_RUN",
           "SIMILAR_PCT", "BARELY_PCT", "GAIN_TOL_PP", "FORMATION_TOL", "LINEAR_R2", "SLOWS_FACTOR",
           "VIEW_FRACTION", "MODES"]

#: Marks the end of the header of REPORT.md (everything after it is a function of the run files).
HEADER_END = "<!-- end of header: everything below is computed from the run files -->"
NOT_RUN = "not run"
#: The two modes of Table II: the authors' code (their numbers) and the paper's method (ours).
MODES = ("authors-code", "paper")
MODE_TITLES = {"authors-code": "authors-code mode", "paper": "paper mode"}

# Thresholds of the claims checklist (stated in the report).
SIMILAR_PCT = 5.0  # "similar": every planner within +-5% of the formation
BARELY_PCT = 2.0  # "barely change": Sequential within +-2% of Seq. w/o inter-robot
GAIN_TOL_PP = 3.0  # a claimed gain (13.9%, 18%) is reproduced when ours is within +-3 percentage points
FORMATION_TOL = 0.01  # authors-code target: formation within 1% of the published value
LINEAR_R2 = 0.95  # "nearly linear": R^2 of a straight-line fit of time vs robots
SLOWS_FACTOR = 2.0  # "slows substantially": the first robot costs >= 2x the mean later increment
VIEW_FRACTION = 0.005  # a robot "views" an actor when >= 0.5% of its image shows that actor

OK, MISS = "✅", "❌"
HOLDS, FAILS, NOTRUN_MARK = "✅ holds", "❌ does not hold", "⬜ not run"


# ----------------------------------------------------------------------------------------------
# Tables: one description, rendered as Markdown and as LaTeX
# ----------------------------------------------------------------------------------------------


def _tex(s: str) -> str:
    """Plain text (with a few Unicode symbols) to LaTeX."""
    s = str(s).replace("**", "")
    s = s.replace("\\", r"\textbackslash{}")
    s = s.replace("r_c", "\x00RC\x00")
    s = s.replace("|", "\x00BAR\x00")
    for a, b in (("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"), ("$", r"\$"), ("{", r"\{"),
                 ("}", r"\}"), ("~", r"\~{}"), ("^", r"\^{}")):
        s = s.replace(a, b)
    for a, b in (("±", r"$\pm$"), ("×", r"$\times$"), ("Δ", r"$\Delta$"), ("≤", r"$\le$"), ("≥", r"$\ge$"),
                 ("−", "-"), ("→", r"$\rightarrow$"), ("·", r"$\cdot$"), ("—", "--"), ("–", "--"),
                 ("✅", "(ok)"), ("❌", "(MISS)"), ("⬜", "(--)"), ("²", r"$^2$"), ("µ", r"$\mu$"), ("≈", r"$\approx$"),
                 ("\x00RC\x00", r"$r_c$"), ("\x00BAR\x00", r"$|$"), ("`", "")):
        s = s.replace(a, b)
    return s


@dataclass
class Table:
    """A table: ``rows`` of cells, each a string or a list of lines (stacked in one cell)."""

    key: str  # file stem under tables/ and LaTeX label
    caption: str
    header: list[str]
    rows: list[list]
    align: str = ""  # one of l, c, r per column (default: l then c)

    def _align(self) -> str:
        return self.align or ("l" + "c" * (len(self.header) - 1))

    def markdown(self) -> str:
        def cell(c) -> str:
            lines = c if isinstance(c, (list, tuple)) else [c]
            return "<br>".join(str(x).replace("|", "\\|") for x in lines)

        sep = {"l": ":---", "c": ":---:", "r": "---:"}
        out = ["| " + " | ".join(cell(h) for h in self.header) + " |",
               "|" + "|".join(sep[a] for a in self._align()) + "|"]
        out += ["| " + " | ".join(cell(c) for c in row) + " |" for row in self.rows]
        return "\n".join(out)

    def latex(self) -> str:
        def cell(c) -> str:
            if isinstance(c, (list, tuple)):
                if len(c) == 1:
                    return _tex(c[0])
                return r"\shortstack{" + r" \\ ".join(_tex(x) for x in c) + "}"
            return _tex(c)

        lines = [f"% {self.key}: generated by greedy_perspectives.report from the run files; do not edit",
                 r"\begin{table}[ht]", r"\centering", r"\small", r"\begin{tabular}{" + self._align() + "}",
                 r"\hline", " & ".join(cell(h) for h in self.header) + r" \\", r"\hline"]
        lines += [" & ".join(cell(c) for c in row) + r" \\" for row in self.rows]
        lines += [r"\hline", r"\end{tabular}", r"\caption{" + _tex(self.caption) + "}",
                  r"\label{tab:" + self.key + "}", r"\end{table}", ""]
        return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# The run files, indexed
# ----------------------------------------------------------------------------------------------


def _ms(values: Iterable[float]) -> tuple[float, float, int]:
    """Mean, population std and count."""
    a = np.asarray(list(values), dtype=np.float64)
    if a.size == 0:
        return math.nan, math.nan, 0
    return float(a.mean()), float(a.std()), int(a.size)


class ReportData:
    """The run records of a results folder, indexed by (group, scenario, planner, compat)."""

    def __init__(self, runs: list[dict]):
        self.runs = runs
        self.by: dict[tuple, list[dict]] = defaultdict(list)
        self.scaling_runs: dict[int, list[dict]] = defaultdict(list)
        names = sorted({r["scenario"] for r in runs if r.get("group") == "scaling"})
        #: the scenario of the scaling experiment (Large in the paper; the first other one otherwise)
        self.scaling_scenario: str | None = "large" if "large" in names else (names[0] if names else None)
        for r in runs:
            group = r.get("group", "main")
            if group == "scaling":
                if r["scenario"] == self.scaling_scenario:
                    self.scaling_runs[int(r.get("robots_requested") or r["robots"])].append(r)
                continue
            self.by[(group, r["scenario"], r["planner"], r["compat"])].append(r)
        for lst in list(self.by.values()) + list(self.scaling_runs.values()):
            lst.sort(key=lambda r: -1 if r["start"] is None else r["start"])

    def get(self, group: str, scenario: str, planner: str, compat: str) -> list[dict]:
        return self.by.get((group, scenario, planner, compat), [])

    def main(self, scenario: str, planner: str, compat: str) -> list[dict]:
        return self.get("main", scenario, planner, compat)

    def values(self, group: str, scenario: str, planner: str, compat: str) -> list[float]:
        return [float(r["per_robot_view_reward"]) for r in self.get(group, scenario, planner, compat)]

    def formation(self, scenario: str, compat: str) -> float | None:
        rs = self.main(scenario, "formation", compat)
        return float(rs[0]["per_robot_view_reward"]) if rs else None

    def groups(self) -> dict[str, int]:
        out: dict[str, int] = defaultdict(int)
        for r in self.runs:
            out[r.get("group", "main")] += 1
        return dict(sorted(out.items()))


def _h1_per_robot(r: dict) -> float:
    """The authors' averaging recomputed from a run's ``R_v(t)`` list: sum over H steps / (H + 1),
    divided by the robots counted."""
    v = np.asarray(r["view_reward"], dtype=np.float64)
    return float(v.sum() / (len(v) + 1) / r["robots_counted"])


def _starts_note(n: int) -> str:
    return "" if n == 10 else f" (n={n})"


def _pct(x: float) -> str:
    return f"{100 * x:+.1f}%"


# ----------------------------------------------------------------------------------------------
# Table I, Table II
# ----------------------------------------------------------------------------------------------


def table_i(scenarios: dict) -> Table:
    """Table I from the scenario files, each checked against the paper's."""
    rows = []
    for name in paper.SCENARIOS:
        sc = scenarios.get(name)
        if sc is None:
            rows.append([name.capitalize()] + [NOT_RUN] * 6)
            continue
        P = paper.TABLE_I[name]
        form = sc.formation.robots_per_actor * sc.n_actors if sc.formation else None
        robots = f"{sc.n_robots}" + (f" (formation {form})" if form is not None and form != sc.n_robots else "")
        ours = (sc.n_robots, sc.n_actors, sc.horizon, sc.world.blocks_flight, form)
        ref = (P.robots, P.actors, P.steps, P.env_collisions, P.formation_robots)
        rows.append([name.capitalize(), robots, str(sc.n_actors), str(sc.horizon),
                     "yes" if sc.world.blocks_flight else "no", str(len(sc.starts)),
                     "yes" if ours == ref else "NO: paper " + str(ref)])
    return Table("table1_scenarios",
                 "Test scenarios (Table I), from the scenario files; the formation planner gets an extra "
                 "robot in Forest to match the number of actors.",
                 ["Test", "Robots", "Actors", "Steps", "Env collision", "Start configs", "Matches paper"], rows)


@dataclass
class Cell:
    """One Table II cell: ours, the paper's, their ratio and (authors-code mode) the target."""

    ours: float | None
    ours_std: float | None
    n: int
    paper: float
    paper_std: float | None
    target: str | None = None
    met: bool | None = None

    @property
    def ratio(self) -> float | None:
        return None if self.ours is None or not self.paper else self.ours / self.paper


def _table_ii_cells(data: ReportData, mode: str) -> dict[tuple[str, str], Cell]:
    cells: dict[tuple[str, str], Cell] = {}
    targets = mode == "authors-code"
    for s in paper.SCENARIOS:
        P = paper.TABLE_II[s]
        f = data.formation(s, mode)
        c = Cell(f, None, 0 if f is None else 1, P.formation, None)
        if targets and f is not None:
            c.target, c.met = "within 1%", abs(f / P.formation - 1) <= FORMATION_TOL + 1e-12
        cells[(s, "formation")] = c
        for col, pm, ps in (("nocol", P.nocol_mean, P.nocol_std), ("sequential", P.seq_mean, P.seq_std)):
            m, sd, n = _ms(data.values("main", s, col, mode))
            c = Cell(None if n == 0 else m, None if n == 0 else sd, n, pm, ps)
            if targets and n:
                c.target, c.met = "within the paper's ± band", abs(m - pm) <= ps + 1e-12
            cells[(s, col)] = c
        rc = [float(r["collision_rate"]) for r in data.main(s, "nocol", mode)]
        m, sd, n = _ms(rc)
        cells[(s, "rc")] = Cell(None if n == 0 else m, None if n == 0 else sd, n, P.collision_rate, None)
    return cells


def _fmt_cell(c: Cell, kind: str) -> list[str]:
    if c.ours is None:
        ref = f"paper {c.paper:.0f}" + ("" if c.paper_std is None else f" ± {c.paper_std:.0f}")
        if kind == "rc":
            ref = f"paper {c.paper:.1f}"
        return [NOT_RUN, ref]
    mark = "" if c.met is None else (" " + (OK if c.met else MISS))
    if kind == "formation":
        return [f"{c.ours:.1f}", f"paper {c.paper:.0f}", f"×{c.ratio:.3f}{mark}"]
    if kind == "rc":
        return [f"r_c = {c.ours:.1f}" + _starts_note(c.n), f"paper {c.paper:.1f}", f"×{c.ratio:.2f}"]
    return [f"{c.ours:.1f} ± {c.ours_std:.1f}" + _starts_note(c.n), f"paper {c.paper:.0f} ± {c.paper_std:.0f}",
            f"×{c.ratio:.3f}{mark}"]


def table_ii(data: ReportData, mode: str) -> tuple[Table, dict[tuple[str, str], Cell]]:
    """Table II in the paper's layout for ``mode``; paper mode adds the round-robin rows."""
    cells = _table_ii_cells(data, mode)
    rows = []
    for s in paper.SCENARIOS:
        rows.append([s.capitalize(), _fmt_cell(cells[(s, "formation")], "formation"),
                     _fmt_cell(cells[(s, "nocol")], "nocol"), _fmt_cell(cells[(s, "rc")], "rc"),
                     _fmt_cell(cells[(s, "sequential")], "sequential")])
    if mode == "paper":
        for s in ("split", "corridor"):
            m, sd, n = _ms(data.values("round-robin", s, "round-robin", "paper"))
            seq = cells[(s, "sequential")].ours
            if n == 0:
                cell = [NOT_RUN, "paper: not reported"]
            else:
                cell = [f"{m:.1f} ± {sd:.1f}" + _starts_note(n), "paper: not reported",
                        f"×{m / seq:.3f} vs our Sequential" if seq else "our Sequential not run"]
            rows.append([f"Round robin: {s.capitalize()}", "—", "—", "—", cell])
        cap = ("Per-robot view reward, mean ± population std over the start configurations, paper mode "
               "(the paper's method). Each cell: ours, the paper's, ours/paper. Round robin (5 rounds, with "
               "constraints, not in the paper) as extra rows in the Sequential column.")
    else:
        cap = ("Per-robot view reward, mean ± population std over the start configurations, authors-code "
               "mode (the authors' code with its quirks). Each cell: ours, the paper's, ours/paper; "
               "✅/❌: target met/missed (formation within 1% of the paper; means within the paper's ± band).")
    header = ["Test", "Formation", "Seq. w/o inter-robot", "r_c (robots collided per trial)", "Sequential"]
    return Table(f"table2_{mode}", cap, header, rows), cells


# ----------------------------------------------------------------------------------------------
# Claims
# ----------------------------------------------------------------------------------------------


@dataclass
class Claim:
    key: str
    mode: str
    status: str  # HOLDS, FAILS or NOTRUN_MARK
    ours: str
    paper: str
    criterion: str

    @property
    def holds(self) -> bool | None:
        return None if self.status == NOTRUN_MARK else self.status == HOLDS


def _status(ok: bool | None) -> str:
    return NOTRUN_MARK if ok is None else (HOLDS if ok else FAILS)


def _scaling_rows(data: ReportData) -> list[dict]:
    rows = []
    for k in sorted(data.scaling_runs):
        rs = data.scaling_runs[k]
        t = _ms(r["seconds"].get("total", 0.0) for r in rs)
        rend = _ms(r["seconds"].get("render", 0.0) for r in rs)
        per = _ms(r["per_robot_view_reward"] for r in rs)
        tot = _ms(r["mean_view_reward"] for r in rs)
        bs = _ms(r["seconds"].get("build", 0.0) + r["seconds"].get("solve", 0.0) for r in rs)
        miss = _ms(r["cache"].get("misses", 0) for r in rs)
        rows.append({"robots": k, "n": t[2], "time_mean": t[0], "time_std": t[1], "render_mean": rend[0],
                     "solve_mean": bs[0], "solve_std": bs[1], "views_mean": miss[0],
                     "per_mean": per[0], "per_std": per[1], "total_mean": tot[0], "total_std": tot[1],
                     "starts": sorted(r["start"] for r in rs)})
    return rows


def claims(data: ReportData, traj: dict[str, dict] | None = None) -> list[Claim]:
    """The paper's claims, checked against our runs in each mode where they apply."""
    out: list[Claim] = []
    for mode in MODES:
        cells = _table_ii_cells(data, mode)
        seq = {s: cells[(s, "sequential")].ours for s in paper.SCENARIOS}
        noc = {s: cells[(s, "nocol")].ours for s in paper.SCENARIOS}
        form = {s: cells[(s, "formation")].ours for s in paper.SCENARIOS}

        # 13.9% in Merge, Corridor, Forest
        sc3 = paper.SEQ_VS_FORMATION_SCENARIOS
        if all(seq[s] is not None and form[s] for s in sc3):
            gains = {s: seq[s] / form[s] - 1 for s in sc3}
            avg = 100 * sum(gains.values()) / len(gains)
            better = sum(g > 0 for g in gains.values())
            ok = better == len(sc3) and abs(avg - paper.SEQ_VS_FORMATION_GAIN_PCT) <= GAIN_TOL_PP
            ours = (f"{avg:+.1f}% on average (" + ", ".join(f"{s.capitalize()} {_pct(g)}" for s, g in gains.items())
                    + f"); Sequential better in {better}/{len(sc3)}")
        else:
            ok, ours = None, NOT_RUN
        out.append(Claim("gain", mode, _status(ok), ours,
                         f"+{paper.SEQ_VS_FORMATION_GAIN_PCT}% (Table II: {paper.table_ii_gain_pct():+.1f}%)",
                         f"Sequential > Formation in all three and the average within ±{GAIN_TOL_PP:g} points"))

        # 18% in Forest with one robot fewer
        if seq["forest"] is not None and form["forest"]:
            g = 100 * (seq["forest"] / form["forest"] - 1)
            ok = g > 0 and abs(g - paper.FOREST_GAIN_PCT) <= GAIN_TOL_PP
            ours = f"{g:+.1f}%"
        else:
            ok, ours = None, NOT_RUN
        out.append(Claim("forest", mode, _status(ok), ours,
                         f"+{paper.FOREST_GAIN_PCT:g}% (Table II: {paper.table_ii_gain_pct(('forest',)):+.1f}%)",
                         f"Sequential > Formation, within ±{GAIN_TOL_PP:g} points"))

        # all planners similar in Split and Large
        parts, oks = [], []
        for s in paper.SIMILAR_SCENARIOS:
            if form[s] and seq[s] is not None and noc[s] is not None:
                d = [noc[s] / form[s] - 1, seq[s] / form[s] - 1]
                oks.append(max(abs(x) for x in d) <= SIMILAR_PCT / 100)
                parts.append(f"{s.capitalize()}: w/o {_pct(d[0])}, Seq. {_pct(d[1])}")
        ok = all(oks) if len(oks) == len(paper.SIMILAR_SCENARIOS) else None
        pp = [f"{s.capitalize()}: w/o {_pct(paper.TABLE_II[s].nocol_mean / paper.TABLE_II[s].formation - 1)}, "
              f"Seq. {_pct(paper.TABLE_II[s].seq_mean / paper.TABLE_II[s].formation - 1)}" for s in paper.SIMILAR_SCENARIOS]
        out.append(Claim("similar", mode, _status(ok), "; ".join(parts) + " vs Formation" if parts else NOT_RUN,
                         "; ".join(pp) + " vs Formation",
                         f"both sequential planners within ±{SIMILAR_PCT:g}% of Formation in Split and Large"))

        # constraints barely change the reward
        parts, diffs = [], []
        for s in paper.SCENARIOS:
            if seq[s] is not None and noc[s]:
                d = seq[s] / noc[s] - 1
                diffs.append(d)
                parts.append(f"{s.capitalize()} {_pct(d)}")
        ok = None if not diffs else all(abs(d) <= BARELY_PCT / 100 for d in diffs)
        pd = [f"{s.capitalize()} {_pct(paper.TABLE_II[s].seq_mean / paper.TABLE_II[s].nocol_mean - 1)}"
              for s in paper.SCENARIOS]
        out.append(Claim("constraints", mode, _status(ok),
                         ("Sequential vs w/o: " + ", ".join(parts)) if parts else NOT_RUN,
                         "Sequential vs w/o: " + ", ".join(pd),
                         f"|Sequential / Seq. w/o − 1| ≤ {BARELY_PCT:g}% in every scenario run"))

        # the no-constraint planner collides
        parts, rcs = [], []
        for s in paper.SCENARIOS:
            c = cells[(s, "rc")]
            if c.ours is not None:
                rcs.append(c.ours)
                parts.append(f"{s.capitalize()} {c.ours:.1f}")
        ok = None if not rcs else all(x > 0 for x in rcs)
        out.append(Claim("collide", mode, _status(ok), ("r_c: " + ", ".join(parts)) if parts else NOT_RUN,
                         "r_c: " + ", ".join(f"{s.capitalize()} {paper.TABLE_II[s].collision_rate:g}"
                                             for s in paper.SCENARIOS),
                         "mean r_c > 0 in every scenario run"))

        # constrained planners never collide
        cons = [r for s in paper.SCENARIOS for r in data.main(s, "sequential", mode)]
        if mode == "paper":
            cons += [r for s in paper.SCENARIOS for r in data.get("round-robin", s, "round-robin", "paper")]
        if cons:
            inter = sum(int(r["inter_robot_collisions"]) for r in cons)
            env = sum(int(r["env_collisions"]) for r in cons)
            ok = inter == 0
            ours = (f"{inter} inter-robot collisions in {len(cons)} constrained runs"
                    f"{' (Sequential and round robin)' if mode == 'paper' else ''}; {env} environment collisions")
        else:
            ok, ours = None, NOT_RUN
        out.append(Claim("no_collisions", mode, _status(ok), ours, "none (implied: constraints enforced)",
                         "zero inter-robot collisions in every constrained run"))

    # scaling: paper mode only (the scaling runs are paper mode)
    rows = _scaling_rows(data)
    ks = [r["robots"] for r in rows]
    if len(rows) >= 3:
        tot = np.array([r["total_mean"] for r in rows])
        inc = np.diff(tot)
        half = len(inc) // 2
        first, last = float(inc[:half].mean()), float(inc[half:].mean())
        rising = bool(np.all(inc >= -0.01 * tot[1:]))
        ok = rising and last < first and tot[-1] > tot[0]
        ours = (f"mean total R_v {tot[0]:.0f} ({ks[0]} robot) → {tot[-1]:.0f} ({ks[-1]} robots); mean gain per "
                f"added robot {first:.0f} (robots {ks[1]}–{ks[half]}) vs {last:.0f} (robots {ks[half + 1]}–{ks[-1]}); "
                f"per-robot {rows[0]['per_mean']:.0f} → {rows[-1]['per_mean']:.0f}")
    else:
        ok, ours = None, NOT_RUN
    out.append(Claim("diminishing", "paper", _status(ok), ours, "Fig. scale (no numbers given)",
                     "total reward never drops (>−1% per step) and the later half's mean increment "
                     "< the first half's"))
    if len(rows) >= 3:
        k = np.array(ks, dtype=float)
        t = np.array([r["time_mean"] for r in rows])
        c = np.polyfit(k, t, 1)
        r2 = 1 - float(((t - np.polyval(c, k)) ** 2).sum()) / max(float(((t - t.mean()) ** 2).sum()), 1e-300)
        ok = r2 >= LINEAR_R2
        tb = np.array([r["solve_mean"] for r in rows])
        cb = np.polyfit(k, tb, 1)
        r2b = 1 - float(((tb - np.polyval(cb, k)) ** 2).sum()) / max(float(((tb - tb.mean()) ** 2).sum()), 1e-300)
        views = [r["views_mean"] for r in rows]
        ours = (f"total time: R² = {r2:.3f} of a linear fit ({c[0]:.2f} s per robot), {t[0]:.2f} s ({ks[0]}) → "
                f"{t[-1]:.2f} s ({ks[-1]} robots), i.e. ×{t[-1] / t[0]:.1f} for ×{ks[-1] / ks[0]:.0f} robots; it is "
                f"mostly rendering, and the views rendered grow sub-linearly ({views[0]:,.0f} → {views[-1]:,.0f}); "
                f"build+solve alone: R² = {r2b:.3f}, {tb[0]:.3f} s → {tb[-1]:.3f} s")
        incr = np.diff(t)
        later = float(incr.mean())
        first_cost = float(t[0]) if ks[0] == 1 else math.nan
        ok2 = None if ks[0] != 1 else first_cost >= SLOWS_FACTOR * later
        ours2 = (f"first robot {first_cost:.2f} s; mean increment per later robot {later:.2f} s "
                 f"(ratio {first_cost / later:.1f})" if ks[0] == 1 and later > 0 else
                 (f"first robot {first_cost:.2f} s; later increments ≤ 0" if ks[0] == 1 else NOT_RUN))
        if ks[0] == 1 and later <= 0:
            ok2 = True
    else:
        ok, ours, ok2, ours2 = None, NOT_RUN, None, NOT_RUN
    out.append(Claim("linear", "paper", _status(ok), ours, "Fig. scale (no numbers given)",
                     f"R² ≥ {LINEAR_R2:g} for a straight line through mean time vs robots"))
    out.append(Claim("slows", "paper", _status(ok2), ours2, "Fig. scale (no numbers given)",
                     f"the 1-robot time ≥ {SLOWS_FACTOR:g}× the mean time added per further robot"))

    # Fig. traj
    for mode in MODES:
        tv = (traj or {}).get(mode)
        if tv is None or "verdict" not in tv:
            note = NOT_RUN if tv is None else tv.get("error", NOT_RUN)
            out.append(Claim("traj", mode, NOTRUN_MARK, note, "Fig. traj", _traj_criterion()))
        else:
            out.append(Claim("traj", mode, _status(tv["verdict"]), tv["summary"], "Fig. traj", _traj_criterion()))
    return out


def _traj_criterion() -> str:
    return (f"Split, Sequential, start 0: every robot views both actors at t=2 and t=14, and at t=9 each "
            f"robot views exactly one actor, two robots per actor (views: ≥ {100 * VIEW_FRACTION:g}% of the image)")


def claims_table(cl: list[Claim]) -> Table:
    rows = [[c.status, paper.CLAIMS[c.key], MODE_TITLES[c.mode], c.ours, c.paper, c.criterion] for c in cl]
    return Table("claims", "The paper's claims checked against our runs.",
                 ["Verdict", "Claim (paper)", "Mode", "Ours", "Paper", "Criterion"], rows, align="llllll")


# ----------------------------------------------------------------------------------------------
# The Split trajectory: which actors each robot views (rendered by our renderer)
# ----------------------------------------------------------------------------------------------


def split_views(record: dict, scenario, renderer, times: tuple[int, ...] = paper.TRAJ_TIMES) -> dict:
    """Per robot and time in ``times``: the fraction of the robot's image showing each actor (face
    ID render at the planning resolution), and the verdict on the paper's Fig. "traj" claim."""
    from dataclasses import replace

    face_actor = np.asarray(renderer.geometry.face_actor)
    fractions: dict[tuple[int, int], list[float]] = {}
    for i, tr in enumerate(record["trajectories"]):
        cam = replace(scenario.robots[i].camera, tilt=float(tr["tilt"]))
        P = np.asarray(tr["poses"], dtype=np.float64)
        for t in times:
            if t >= len(P):
                continue
            ids = renderer.ids(cam, P[t], t)
            vis = ids[ids > 0] - 1
            counts = np.bincount(face_actor[vis], minlength=scenario.n_actors)
            fractions[(i, t)] = [float(c) / ids.size for c in counts]
    n = len(record["trajectories"])
    views = {k: [a for a, f in enumerate(v) if f >= VIEW_FRACTION] for k, v in fractions.items()}
    desc, ok, parts = [], True, []
    for j, t in enumerate(times):
        vt = [views.get((i, t)) for i in range(n)]
        if any(v is None for v in vt):
            ok = False
            desc.append(f"t={t}: beyond the horizon")
            parts.append(False)
            continue
        both = sum(len(v) == scenario.n_actors for v in vt)
        if j == 1:  # the middle time: pairs, each viewing one actor
            single = [v[0] for v in vt if len(v) == 1]
            per_actor = [single.count(a) for a in range(scenario.n_actors)]
            good = len(single) == n and all(c == n // scenario.n_actors for c in per_actor)
            desc.append(f"t={t}: {len(single)}/{n} view one actor (robots per actor: "
                        + ", ".join(str(c) for c in per_actor) + ")")
        else:
            good = both == n
            desc.append(f"t={t}: {both}/{n} view both actors")
        ok &= good
        parts.append(bool(good))
    return {"fractions": fractions, "views": views, "verdict": bool(ok), "summary": "; ".join(desc), "parts": parts,
            "start": record["start"], "compat": record["compat"]}


# ----------------------------------------------------------------------------------------------
# Deviations from the published numbers, and timing
# ----------------------------------------------------------------------------------------------


def rescore_own_cameras(records: list[dict], scenario, oracle) -> list[float]:
    """Per-robot view reward of each run's trajectories re-evaluated with every robot's own camera
    (the authors-camera runs report the densities of the camera their state-keyed cache reused)."""
    from .oracle import view_reward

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


def deviations_table(data: ReportData, rescored: dict[str, list[float] | str] | None = None) -> Table:
    """Sequential planner's mean per-robot view reward per scenario, paper mode, and the effect of
    each of the authors' deviations switched on alone; formation paper vs authors."""

    def delta(v: float | None, base: float | None, n: int | None = None) -> list[str]:
        if v is None or base is None:
            return [NOT_RUN]
        return [f"{v:.1f}" + ("" if n is None else _starts_note(n)), f"Δ {v - base:+.1f} ({_pct(v / base - 1)})"]

    rows = []
    for s in paper.SCENARIOS:
        base_runs = data.main(s, "sequential", "paper")
        base, _, nb = _ms(r["per_robot_view_reward"] for r in base_runs)
        base = None if nb == 0 else base
        h1, _, nh = _ms(_h1_per_robot(r) for r in base_runs)
        st, _, ns = _ms(data.values("quirks", s, "sequential", "authors-stationary"))
        cam, _, nc = _ms(data.values("quirks", s, "sequential", "authors-camera"))
        rs_val = (rescored or {}).get(s)
        if isinstance(rs_val, list) and rs_val:
            rcam = delta(_ms(rs_val)[0], None if base is None else base)
        else:
            rcam = [NOT_RUN if rs_val is None else str(rs_val)]
        allq, _, na = _ms(data.values("main", s, "sequential", "authors-code"))
        vals = {"h1": None if nh == 0 else h1, "st": None if ns == 0 else st, "cam": None if nc == 0 else cam,
                "all": None if na == 0 else allq}
        if base is not None and all(vals[k] is not None for k in ("h1", "st", "cam")):
            summed = base + sum(vals[k] - base for k in ("h1", "st", "cam"))
            sum_cell = delta(summed, base)
        else:
            sum_cell = [NOT_RUN]
        fp, fa = data.formation(s, "paper"), data.formation(s, "authors-code")
        rows.append([s.capitalize(), [NOT_RUN] if base is None else [f"{base:.1f}" + _starts_note(nb)],
                     delta(vals["h1"], base, nh), delta(vals["st"], base, ns), delta(vals["cam"], base, nc),
                     rcam, sum_cell, delta(vals["all"], base, na),
                     [NOT_RUN] if fp is None else [f"{fp:.1f}"], delta(fa, fp)])
    return Table("deviations",
                 "Effect of each of the authors' deviations alone on the mean per-robot view reward of the "
                 "Sequential planner (Δ vs paper mode), all of them together (authors-code), and the formation "
                 "baseline as the authors coded it vs the paper's.",
                 ["Test", "Sequential, paper mode", "H+1 averaging (recomputed)", "stationary dx+dy==0",
                  "state-keyed camera cache (as reported)", "same plans, own cameras", "sum of the three",
                  "authors-code (all)", "Formation, paper",
                  "Formation, authors"], rows)


def formation_quirks_table(data: ReportData) -> Table:
    """The formation baseline with each of the authors' two formation deviations alone and together."""
    rows = []
    for s in paper.SCENARIOS:
        base = data.formation(s, "paper")
        cells = [s.capitalize(), NOT_RUN if base is None else f"{base:.1f}"]
        for group, compat in (("quirks", "authors-formation"), ("quirks", "authors-inside"), ("main", "authors-code")):
            rs = data.get(group, s, "formation", compat)
            v = rs[0]["per_robot_view_reward"] if rs else None
            if v is None or base is None:
                cells.append(NOT_RUN)
            else:
                cells.append([f"{v:.1f}", f"Δ {v - base:+.1f} ({_pct(v / base - 1)})"])
        pub = paper.TABLE_II[s].formation
        v = data.formation(s, "authors-code")
        cells.append(NOT_RUN if v is None else f"{pub:g} (×{v / pub:.3f})")
        rows.append(cells)
    return Table("formation_quirks",
                 "The formation baseline: the paper's (joint orientations maximising the view reward), each of the "
                 "authors' two deviations alone, both together (authors-code), and the published value.",
                 ["Test", "Formation, paper", "first-group plain-sum criterion", "view from inside obstacles",
                  "authors-code (both)", "published"], rows)


def formation_table(data: ReportData) -> Table:
    """The formation baseline per mode: robots flown and counted, reward, and the collisions it ignores."""
    rows = []
    for s in paper.SCENARIOS:
        row = [s.capitalize()]
        for mode in ("paper", "authors-code"):
            rs = data.main(s, "formation", mode)
            if not rs:
                row += [NOT_RUN, NOT_RUN]
                continue
            r = rs[0]
            seq = _ms(data.values("main", s, "sequential", mode))
            vs = "" if seq[2] == 0 else f", Sequential/Formation ×{seq[0] / r['per_robot_view_reward']:.3f}"
            row += [f"{r['per_robot_view_reward']:.1f} ({r['robots']} flown / {r['robots_counted']} counted){vs}",
                    f"{r['env_collisions']} env robot-steps, {r['inter_robot_collisions']} inter-robot, r_c {r['collision_rate']}"]
        rows.append(row)
    return Table("formation", "The formation baseline in both modes: per-robot view reward, and the environment and "
                 "inter-robot collisions it ignores (robot-steps in a blocked cell; same-cell pairs).",
                 ["Test", "paper mode: reward", "paper mode: collisions", "authors-code: reward",
                  "authors-code: collisions"], rows)


def timing_table(data: ReportData) -> Table:
    rows = []
    for (group, s, planner, compat), rs in sorted(data.by.items(), key=lambda kv: (
            paper.SCENARIOS.index(kv[0][1]) if kv[0][1] in paper.SCENARIOS else 99, kv[0])):
        t = _ms(r["seconds"].get("total", 0.0) for r in rs)
        rend = _ms(r["seconds"].get("render", 0.0) for r in rs)
        solve = _ms(r["seconds"].get("solve", 0.0) + r["seconds"].get("build", 0.0) for r in rs)
        states = _ms(sum(r["states_explored"]) for r in rs)
        hits = sum(r["cache"].get("hits", 0) for r in rs)
        miss = sum(r["cache"].get("misses", 0) for r in rs)
        rows.append([s.capitalize(), planner, compat, group, str(t[2]), f"{t[0]:.2f} ± {t[1]:.2f}",
                     f"{rend[0]:.2f}", f"{solve[0]:.2f}", f"{states[0]:,.0f}",
                     "—" if hits + miss == 0 else f"{100 * hits / (hits + miss):.1f}%"])
    return Table("timing", "Planning time per run (seconds, mean ± std over the runs), from the run files. "
                 "Runs share a warm oracle cache (disk and memory), so these are mostly planning, not "
                 "rendering, times; the scaling runs below start from an empty cache.",
                 ["Test", "Planner", "Mode", "Group", "Runs", "Total s", "Render s", "Build+solve s",
                  "States explored", "Cache hits"], rows, align="lllccccccc")


def scaling_table(data: ReportData) -> Table:
    rows = [[str(r["robots"]), str(r["n"]), f"{r['time_mean']:.2f} ± {r['time_std']:.2f}", f"{r['render_mean']:.2f}",
             f"{r['solve_mean']:.3f}", f"{r['views_mean']:,.0f}",
             f"{r['per_mean']:.1f} ± {r['per_std']:.1f}", f"{r['total_mean']:.1f} ± {r['total_std']:.1f}"]
            for r in _scaling_rows(data)]
    name = (data.scaling_scenario or "large").capitalize()
    return Table("scaling", f"Scaling in {name} (Sequential, paper mode, each run with an empty oracle cache): "
                 "planning time and view reward vs the number of robots, mean ± std over start configurations.",
                 ["Robots", "Starts", "Planning time s", "of which render s", "build+solve s", "Views rendered",
                  "Per-robot view reward", "Total view reward (mean R_v)"], rows)


def coverage_table(data: ReportData) -> Table:
    def n(group, s, planner, compat) -> int:
        return len(data.get(group, s, planner, compat))

    rows = []
    for s in paper.SCENARIOS:
        row = [s.capitalize()]
        for mode in MODES:
            a, b, c = n("main", s, "sequential", mode), n("main", s, "nocol", mode), n("main", s, "formation", mode)
            row.append(NOT_RUN if a + b + c == 0 else f"{a} / {b} / {c}")
        for q in ("authors-stationary", "authors-camera"):
            k = n("quirks", s, "sequential", q)
            row.append(NOT_RUN if k == 0 else str(k))
        if s in ("split", "corridor"):
            k = n("round-robin", s, "round-robin", "paper")
            row.append(NOT_RUN if k == 0 else str(k))
        else:
            row.append("—")
        if s == "large":
            k = sum(len(v) for v in data.scaling_runs.values())
            row.append(NOT_RUN if k == 0 else f"{k} ({len(data.scaling_runs)} team sizes)")
        else:
            row.append("—")
        rows.append(row)
    return Table("coverage", "Runs found per scenario (Sequential / Seq. w/o / Formation runs; quirk, round-robin "
                 "and scaling runs).",
                 ["Test", "paper mode", "authors-code mode", "authors-stationary", "authors-camera", "round robin",
                  "scaling"], rows)


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------


class _Renderers:
    """One renderer per scenario, created on first use (an oracle without disk cache owns it)."""

    def __init__(self):
        self.oracles: dict[str, object] = {}
        self.info: dict | None = None

    def oracle(self, scenario):
        from .oracle import RewardOracle

        if scenario.name not in self.oracles:
            self.oracles[scenario.name] = RewardOracle(scenario, cache_dir=False)
        return self.oracles[scenario.name]

    def get(self, scenario):
        r = self.oracle(scenario).renderer
        if self.info is None:
            self.info = r.info
        return r

    def close(self) -> None:
        for o in self.oracles.values():
            try:
                o.close()
            except Exception:  # pragma: no cover - best effort at shutdown
                pass
        self.oracles.clear()


def _plan_inputs(record: dict, scenario) -> tuple[list[np.ndarray], list, list[str]]:
    from dataclasses import replace

    poses = [np.asarray(tr["poses"], dtype=np.float64) for tr in record["trajectories"]]
    cams = [replace(scenario.robots[i].camera, tilt=float(tr["tilt"])) for i, tr in enumerate(record["trajectories"])]
    names = [tr["name"] for tr in record["trajectories"]]
    return poses, cams, names


def _first_start(data: ReportData, s: str, planner: str = "sequential", mode: str = "paper") -> dict | None:
    rs = data.main(s, planner, mode)
    return rs[0] if rs else None


def make_figures(out: Path, data: ReportData, scenarios: dict, renderers: _Renderers,
                 traj: dict, progress: Callable[[str], None], only: set[str] | None = None) -> dict[str, str]:
    """Every figure (or those named in ``only``); returns name -> relative path, or name ->
    "failed: ..." / "not run"."""
    from . import figures as F

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    made: dict[str, str] = {}

    def attempt(name: str, fn: Callable[[], Path | None]) -> None:
        if only is not None and name not in only:
            return
        progress(f"figure {name}")
        try:
            p = fn()
            made[name] = NOT_RUN if p is None else os.path.relpath(p, out).replace(os.sep, "/")
        except Exception as exc:  # a broken figure must not lose the report
            made[name] = f"failed: {type(exc).__name__}: {exc}"

    names = [s for s in paper.SCENARIOS if s in scenarios]
    attempt("scenarios", lambda: F.scenario_maps([scenarios[s] for s in names], fig_dir / "scenarios.png"))

    def box():
        values = {}
        for mode in MODES:
            panel = {}
            for s in paper.SCENARIOS:
                f = data.formation(s, mode)
                if not f:
                    continue
                d = {p: [v / f for v in data.values("main", s, p, mode)] for p in ("nocol", "sequential")}
                d = {p: v for p, v in d.items() if v}
                if d:
                    panel[s] = d
            values[mode] = panel
        if not any(values.values()):
            return None
        ref = {s: {"nocol": paper.TABLE_II[s].nocol_mean / paper.TABLE_II[s].formation,
                   "sequential": paper.TABLE_II[s].seq_mean / paper.TABLE_II[s].formation} for s in paper.SCENARIOS}
        return F.normalised_boxplots(values, fig_dir / "results_normalised.png", list(paper.SCENARIOS),
                                     titles={m: f"{MODE_TITLES[m]}: per start, / Formation" for m in MODES},
                                     reference=ref)

    attempt("results_normalised", box)
    for mode in MODES:
        def rt(mode=mode):
            series = {}
            for s in paper.SCENARIOS:
                d = {}
                for p in ("formation", "nocol", "sequential"):
                    rs = data.main(s, p, mode)
                    if rs:
                        d[p] = np.array([r["view_reward"] for r in rs])
                if mode == "paper":
                    rs = data.get("round-robin", s, "round-robin", "paper")
                    if rs:
                        d["round-robin"] = np.array([r["view_reward"] for r in rs])
                if d:
                    series[s] = d
            if not series:
                return None
            return F.reward_over_time(series, fig_dir / f"reward_over_time_{mode}.png", list(paper.SCENARIOS),
                                      title=f"View reward R_v(t) over time, {MODE_TITLES[mode]} (mean ± std over starts)")
        attempt(f"reward_over_time_{mode}", rt)

    rows = _scaling_rows(data)
    attempt("scaling", lambda: F.scaling_figure(rows, fig_dir / "scaling.png",
                                                title=f"Scaling: Sequential, {_scaling_label(data)}, empty cache per run")
            if rows else None)

    def traj_fig():
        rec = _first_start(data, "split")
        if rec is None or "split" not in scenarios:
            return None
        sc = scenarios["split"]
        poses, cams, nm = _plan_inputs(rec, sc)
        tv = traj.get("paper") or {}
        caps = {}
        for (i, t), fr in tv.get("fractions", {}).items():
            caps[(i, t)] = " · ".join(f"{sc.actors[a].name} {100 * f:.1f}%" for a, f in enumerate(fr))
        return F.trajectory_views(sc, poses, cams, renderers.get(sc), fig_dir / "split_trajectory.png",
                                  times=paper.TRAJ_TIMES, names=nm, captions=caps,
                                  title=f"Split: Sequential plan, start {rec['start']} (paper mode)")

    attempt("split_trajectory", traj_fig)
    for s in names:
        def gif(s=s):
            rec = _first_start(data, s)
            if rec is None:
                return None
            sc = scenarios[s]
            poses, cams, _ = _plan_inputs(rec, sc)
            return F.plan_animation(sc, poses, cams, renderers.get(sc), fig_dir / f"{s}_sequential.gif",
                                    title=f"{s.capitalize()}: Sequential, start {rec['start']} (paper mode)")
        attempt(f"{s}_gif", gif)
    return made


# ----------------------------------------------------------------------------------------------
# The report
# ----------------------------------------------------------------------------------------------


def _versions() -> str:
    import importlib.metadata as md

    parts = [f"greedy-perspectives {__version__}", f"Python {platform.python_version()}"]
    for pkg in ("numpy", "matplotlib", "moderngl", "pillow"):
        try:
            parts.append(f"{pkg} {md.version(pkg)}")
        except md.PackageNotFoundError:
            pass
    return ", ".join(parts)


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{platform.system()} {platform.release()} ({platform.machine()}), {cpu}, {os.cpu_count()} CPUs"


def _command(out: Path, figures: bool) -> str:
    exe = os.path.basename(sys.argv[0]) if sys.argv else ""
    if exe.startswith("greedy-perspectives") or exe == "__main__.py":
        return " ".join(["greedy-perspectives"] + sys.argv[1:])
    return f"greedy_perspectives.report.write_report({str(out)!r}, figures={figures})"


def _scaling_label(data: ReportData) -> str:
    if not data.scaling_runs:
        return NOT_RUN
    ks = sorted(data.scaling_runs)
    return f"{data.scaling_scenario.capitalize()}, {ks[0]}..{ks[-1]} robots"


def _scaling_note(data: ReportData) -> str:
    rows = _scaling_rows(data)
    if not rows:
        return ""
    per_view = [r["render_mean"] / r["views_mean"] * 1e6 for r in rows if r["views_mean"]]
    rng = f"{min(per_view):.0f}–{max(per_view):.0f} µs" if per_view else NOT_RUN
    return ("Every scaling run starts from an empty oracle cache, so its time includes rendering every view it "
            "needs (*views rendered* = cache misses; robots 1.. share cameras by tilt, so later robots reuse "
            "earlier robots' views). The wall-clock times are noisy: the sweep ran two worker processes on a "
            f"shared machine and the mean time per rendered view varied over {rng} between team sizes; the "
            "number of views rendered is the deterministic part of the cost." + _scaling_consistency(data))


def _scaling_consistency(data: ReportData) -> str:
    """Sanity check: a scaling run with the scenario's full team must equal the main paper-mode
    Sequential run of the same start (same planner, same robots; only the cache differs)."""
    name = data.scaling_scenario
    full = {r["start"]: r for r in data.main(name, "sequential", "paper")} if name else {}
    pairs, scale = [], 1.0
    for k, rs in data.scaling_runs.items():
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


def _deviation_text(data: ReportData, scenarios: dict) -> list[str]:
    """The systematic differences from the published numbers, with what the run files say."""
    L = []
    fr = [abs(data.formation(s, "authors-code") / paper.TABLE_II[s].formation - 1) for s in paper.SCENARIOS
          if data.formation(s, "authors-code") is not None]
    form_note = ("" if not fr else f" (the authors-code formation, averaged over H, is within {100 * max(fr):.1f}% "
                 "of the published formation values)")
    hs = ", ".join(f"{s.capitalize()} H={scenarios[s].horizon}: ×{scenarios[s].horizon / (scenarios[s].horizon + 1):.4f} "
                   f"({_pct(scenarios[s].horizon / (scenarios[s].horizon + 1) - 1)})"
                   for s in paper.SCENARIOS if s in scenarios)
    L.append("1. **H+1 averaging.** The authors' scripts take the mean of a per-step CSV column that has H+1 rows, "
             "the last one empty, so every sequential per-robot reward is scaled by H/(H+1): " + hs + ". "
             "The column *H+1 averaging* recomputes it from the paper-mode runs' `view_reward` lists; "
             "authors-code mode applies it to the sequential planners only" + form_note + ".")
    # formation: which groups did the authors' formation optimise
    parts = []
    for s in paper.SCENARIOS:
        rs = data.main(s, "formation", "authors-code")
        if rs and isinstance(rs[0].get("info", {}).get("orientations"), list):
            o = np.asarray(rs[0]["info"]["orientations"])
            if o.ndim == 2:
                fixed = [g for g in range(o.shape[1]) if len(set(o[:, g].tolist())) == 1 and o[0, g] == 0]
                parts.append(f"{s.capitalize()}: groups {fixed} of {o.shape[1]} never leave orientation 0"
                             if fixed else f"{s.capitalize()}: every group rotates")
    L.append("2. **Formation.** The authors' formation picks each step's orientation by the plain sum of the "
             "densities (no square root) seen by the first actor's group only (a loop bound bug), and the other "
             "groups keep orientation 0. From the authors-code formation runs: " +
             ("; ".join(parts) if parts else NOT_RUN) + ". Columns *Formation, paper / authors*.")
    tilts = "; ".join(f"{s.capitalize()} " + ", ".join(f"{r.camera.tilt:g}" for r in scenarios[s].robots[:4])
                      + (", ..." if scenarios[s].n_robots > 4 else "") for s in paper.SCENARIOS if s in scenarios)
    L.append("3. **Camera cache keyed by state.** The authors cache views by state only, so the first robot to "
             "explore a state fixes the camera (tilt) its view was rendered with for every later robot. The "
             "shipped tilts per robot are " + tilts + " (rad from straight down). Column *state-keyed camera "
             "cache (as reported)*: the authors-camera runs' own numbers, which (like the authors') score each "
             "robot with the densities of the camera the cache reused; *same plans, own cameras*: those "
             "trajectories re-scored with every robot's real camera, i.e. what the drones would actually see.")
    # stationary: anti-diagonal moves in the runs
    def anti(mode_group):
        n_anti = n_all = 0
        for s in paper.SCENARIOS:
            for r in data.get(*mode_group(s)):
                for tr in r["trajectories"]:
                    st = np.asarray(tr.get("states", []))
                    if st.ndim == 2 and len(st) > 1:
                        d = np.diff(st[:, :2], axis=0)
                        n_anti += int(((d[:, 0] + d[:, 1] == 0) & (d[:, 0] != 0)).sum())
                        n_all += len(d)
        return n_anti, n_all

    a1, n1 = anti(lambda s: ("quirks", s, "sequential", "authors-stationary"))
    a0, n0 = anti(lambda s: ("main", s, "sequential", "paper"))
    moves = (f"anti-diagonal moves are {a1} of {n1} steps ({100 * a1 / n1:.1f}%) in the authors-stationary runs "
             f"and {a0} of {n0} ({100 * a0 / n0:.1f}%) in paper mode" if n1 and n0 else NOT_RUN)
    L.append("4. **Stationary reward bug.** The code pays the stationary reward when `dx + dy == 0`, which also "
             "rewards the anti-diagonal moves (1,−1) and (−1,1) (and never checks the rotation). Measured: " +
             moves + ". Column *stationary dx+dy==0* (authors-stationary runs).")
    acts = []
    for s in paper.SCENARIOS:
        if s in scenarios:
            m = scenarios[s].motion
            acts.append(f"{s.capitalize()} {len(m.translations(scenarios[s].world.grid_size))} moves × "
                        f"{len(m.heading_changes())} heading changes")
    L.append("5. **Velocities not used.** The velocity bounds in the authors' yaml files are not used by their "
             "code; converted to a distance per step they would not allow a single grid cell of motion "
             "(REFERENCE.md). The code, and both our modes, use the 9 neighbouring cells and ±1 heading step: " +
             ", ".join(acts) + ". Not isolated: no run toggles it (the robots could not move).")
    inside = []
    for s in paper.SCENARIOS:
        rs = data.get("quirks", s, "formation", "authors-inside")
        base = data.formation(s, "paper")
        if rs and base is not None:
            inside.append(f"{s.capitalize()} {_pct(rs[0]['per_robot_view_reward'] / base - 1)}")
    L.append("6. **Cameras inside obstacles.** The formation ignores collisions, so some of its cameras sit inside "
             "obstacles (the environment collisions in the formation table). A plain OpenGL render, like the "
             "authors', then shows what the near plane's window in the obstacle's faces lets through; ours says "
             "such a camera sees nothing (both paths, `inside=\"blind\"`), and authors-code mode switches to the "
             "authors' behaviour (`inside=\"near-clip\"`). Effect on the paper-mode formation: " +
             (", ".join(inside) if inside else NOT_RUN) + " (table below, column *view from inside obstacles*).")
    return L


def write_report(out: str | os.PathLike, figures: bool = True, sweep_seconds: float | None = None,
                 progress: Callable[[str], None] | None = None, command: str | None = None) -> Path:
    """Write ``<out>/REPORT.md``, ``<out>/tables/*.tex`` and (if ``figures``) ``<out>/figures/``
    from the run files under ``<out>/runs``; returns the path of REPORT.md."""
    from .scenario import load

    out = Path(out)
    say = progress or (lambda m: None)
    runs = load_runs(out) if (out / "runs").is_dir() else []
    data = ReportData(runs)
    say(f"report: {len(runs)} run files")
    scenarios = {}
    for s in paper.SCENARIOS:
        try:
            scenarios[s] = load(s)
        except Exception:  # a missing scenario file leaves its rows "not run"
            pass

    renderers = _Renderers()
    try:
        traj: dict[str, dict] = {}
        for mode in MODES:
            rec = _first_start(data, "split", "sequential", mode)
            if rec is not None and "split" in scenarios:
                try:
                    traj[mode] = split_views(rec, scenarios["split"], renderers.get(scenarios["split"]))
                except Exception as exc:
                    traj[mode] = {"error": f"not evaluated ({type(exc).__name__}: {exc})"}

        rescored: dict[str, list[float] | str] = {}
        for s in paper.SCENARIOS:
            recs = data.get("quirks", s, "sequential", "authors-camera")
            if recs and s in scenarios:
                say(f"report: re-scoring {len(recs)} authors-camera runs of {s} with each robot's own camera")
                try:
                    rescored[s] = rescore_own_cameras(recs, scenarios[s], renderers.oracle(scenarios[s]))
                except Exception as exc:
                    rescored[s] = f"not evaluated ({type(exc).__name__})"

        t1 = table_i(scenarios)
        t2 = {m: table_ii(data, m) for m in MODES}
        cl = claims(data, traj)
        tables = [coverage_table(data), t1, t2["authors-code"][0], t2["paper"][0], claims_table(cl),
                  deviations_table(data, rescored), formation_quirks_table(data), formation_table(data),
                  timing_table(data), scaling_table(data)]
        tdir = out / "tables"
        for t in tables:
            write_text_atomic(tdir / f"{t.key}.tex", t.latex())
        made = make_figures(out, data, scenarios, renderers, traj, say) if figures else {}
        gl = renderers.info
    finally:
        renderers.close()

    md = _compose(out, data, scenarios, tables, t2, cl, traj, made, figures, sweep_seconds, gl,
                  command or _command(out, figures))
    path = out / "REPORT.md"
    write_text_atomic(path, md)
    say(f"report: {path}")
    return path


def _compose(out, data, scenarios, tables, t2, cl, traj, made, figures, sweep_seconds, gl, command) -> str:
    by = {t.key: t for t in tables}
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    total_run_s = sum(float(r["seconds"].get("total", 0.0)) for r in data.runs)
    wall = NOT_RUN if sweep_seconds is None else f"{sweep_seconds:.1f} s ({sweep_seconds / 60:.1f} min)"
    versions = sorted({str(r.get("version", "?")) for r in data.runs})
    L = ["# Reproduction report: Greedy Perspectives (multi-drone view planning)", "",
         f"- **Produced by:** `{command}`",
         f"- **Date:** {now}",
         f"- **Machine:** {_machine()}" + (f"; OpenGL: {gl.get('renderer')} ({gl.get('backend')})" if gl else ""),
         f"- **Versions:** {_versions()}; run files written by version(s) {', '.join(versions) or NOT_RUN}",
         f"- **Sweep wall time:** {wall}",
         "", HEADER_END, ""]

    # at a glance
    cells = t2["authors-code"][1]
    targeted = [(k, c) for k, c in cells.items() if c.met is not None]
    missed = [(k, c) for k, c in targeted if not c.met]
    col_name = {"formation": "Formation", "nocol": "Seq. w/o", "sequential": "Sequential"}
    L += ["## At a glance", ""]
    L.append(f"- {len(data.runs)} run files under `runs/` (" +
             ", ".join(f"{g}: {n}" for g, n in data.groups().items()) + "); the sum of their planning times is "
             f"{total_run_s:.1f} s.")
    if targeted:
        L.append(f"- **authors-code mode** (their code, quirks included) meets its target in {len(targeted) - len(missed)} "
                 f"of {len(targeted)} Table II cells (formation within {100 * FORMATION_TOL:g}%, means within the "
                 "paper's ± band)." + ("" if not missed else " **Missed:** " + "; ".join(
                     f"{k[0].capitalize()} {col_name[k[1]]} {c.ours:.1f} vs {c.paper:.0f}"
                     + ("" if c.paper_std is None else f" ± {c.paper_std:.0f}") for k, c in missed) + "."))
    else:
        L.append(f"- authors-code mode: {NOT_RUN}.")
    pc = t2["paper"][1]
    pr = [f"{s.capitalize()} ×{pc[(s, 'sequential')].ratio:.3f}" for s in paper.SCENARIOS
          if pc[(s, "sequential")].ours is not None]
    pf = [f"{s.capitalize()} ×{pc[(s, 'formation')].ratio:.3f}" for s in paper.SCENARIOS
          if pc[(s, "formation")].ours is not None]
    L.append("- **paper mode** (the paper's method, our headline): Sequential ours/paper " +
             (", ".join(pr) if pr else NOT_RUN) + "; Formation ours/paper " + (", ".join(pf) if pf else NOT_RUN) + ".")
    fails = [c for c in cl if c.holds is False]
    holds = [c for c in cl if c.holds]
    nr = [c for c in cl if c.holds is None]
    L.append(f"- Claims: {len(holds)} hold, {len(fails)} do not hold, {len(nr)} not run/evaluated (checks over both "
             "modes, see below).")
    for c in fails:
        L.append(f"  - **Does not hold ({MODE_TITLES[c.mode]}):** {paper.CLAIMS[c.key]} Ours: {c.ours}.")
    L.append("")

    L += ["## Runs found", "", by["coverage"].markdown(), "",
          "Starts are the authors' 10 start configurations (`starts.csv`); a cell with fewer starts than 10 "
          "says `(n=...)`. LaTeX versions of every table are in `tables/`.", ""]

    L += ["## Table I: scenarios", "", by["table1_scenarios"].markdown(), ""]

    L += ["## Table II: per-robot view reward", "",
          "Per-robot view reward = mean over time steps of R_v(t) divided by the number of robots (Forest: 2 "
          "for both planners); mean ± population std over the start configurations; r_c = robots of the "
          "planner without constraints that share a cell with another robot at some step, mean per run. "
          "Each cell shows ours, the paper's value and the ratio ours/paper.", "",
          "### authors-code mode: what matching the published numbers looks like", "",
          "The authors' code with all its deviations from the paper switched on (see *Why our numbers differ*). "
          f"Targets: formation within {100 * FORMATION_TOL:g}% of the published value, sequential means within the "
          "published ± band; ✅ meets, ❌ misses.", "", by["table2_authors-code"].markdown(), "",
          "### paper mode: the paper's method done right (our headline)", "", by["table2_paper"].markdown(), ""]

    L += ["## The paper's claims", "",
          f"Thresholds: *similar* = within ±{SIMILAR_PCT:g}% of the formation; *barely change* = Sequential within "
          f"±{BARELY_PCT:g}% of Seq. w/o inter-robot; a quoted gain (13.9%, 18%) is reproduced when ours is within "
          f"±{GAIN_TOL_PP:g} percentage points and has the same sign; *nearly linear* = R² ≥ {LINEAR_R2:g}; *slows "
          f"substantially* = the first robot costs ≥ {SLOWS_FACTOR:g}× the mean time each later robot adds; a robot "
          f"*views* an actor when ≥ {100 * VIEW_FRACTION:g}% of its image shows it. The scaling runs exist in "
          "paper mode only.", "", by["claims"].markdown(), ""]
    if fails:
        L += ["**Claims that do not hold:**", ""]
        L += [f"- {paper.CLAIMS[c.key]} ({MODE_TITLES[c.mode]}) — ours: {c.ours}; paper: {c.paper}." for c in fails]
        L.append("")

    L += ["## Why our numbers differ from the published ones", "",
          "Each systematic difference between the paper's method and the authors' code (REFERENCE.md), and what "
          "it does to the numbers here:", ""]
    L += _deviation_text(data, scenarios) + [""]
    L += ["Each effect isolated (Sequential, mean per-robot view reward over the starts run; Δ vs paper mode):", "",
          by["deviations"].markdown(), "",
          "The *sum of the three* adds the three single effects; comparing it with *authors-code (all)* shows "
          "how much the effects interact.", "",
          "The formation baseline, each of its two deviations alone (per-robot view reward; Δ vs paper mode):", "",
          by["formation_quirks"].markdown(), ""]

    L += ["## Notes on the results", ""]
    pc, ac = t2["paper"][1], t2["authors-code"][1]
    fr = [(s, pc[(s, "formation")], pc[(s, "sequential")]) for s in paper.SCENARIOS
          if pc[(s, "formation")].ours is not None]
    if fr:
        above = [s.capitalize() for s, f, q in fr if q.ours is not None and f.ours > q.ours]
        L.append("- **The formation baseline done as the paper describes is much stronger than the published one.** "
                 "Paper-mode Formation / published: " + ", ".join(f"{s.capitalize()} ×{f.ratio:.3f}" for s, f, _ in fr)
                 + ". It beats our Sequential planner in " + (", ".join(above) if above else "no scenario")
                 + " — this is why the paper-mode claims about Formation fail. It ignores the motion model and all "
                 "collisions (table below), so it is optimistic, as the paper says.")
    L += ["", by["formation"].markdown(), ""]
    rc = [(s, pc[(s, "rc")], ac[(s, "rc")]) for s in paper.SCENARIOS if pc[(s, "rc")].ours is not None
          and ac[(s, "rc")].ours is not None]
    if rc:
        L.append("- **Collision rate r_c of Seq. w/o inter-robot**, paper mode / authors-code mode / published: " +
                 ", ".join(f"{s.capitalize()} {p_.ours:.1f} / {a_.ours:.1f} / {p_.paper:g}" for s, p_, a_ in rc) +
                 ". r_c differs between the modes; which quirk changes it is not isolated here (the quirk runs use "
                 "the constrained planner).")
        L.append("")

    L += ["## Timing", "", f"- Sweep wall time (the whole `reproduce` sweep): {wall}.",
          f"- Sum of the per-run planning times in the run files: {total_run_s:.1f} s.", "",
          f"### Scaling ({_scaling_label(data)})", "",
          by["scaling"].markdown() if by["scaling"].rows else f"Scaling: {NOT_RUN}.", "", _scaling_note(data), "",
          "<details><summary>Per-run planning times (every group)</summary>", "", by["timing"].markdown(), "",
          "</details>", ""]

    L += ["## Figures", ""]
    if not figures:
        L += ["Figures not made (`--no-figures`).", ""]
    else:
        def fig(name: str, caption: str) -> None:
            p = made.get(name, NOT_RUN)
            if p == NOT_RUN or p.startswith("failed"):
                L.extend([f"*{caption}* — {p}.", ""])
            else:
                L.extend([f"![{name}]({p})", "", f"*{caption}*", ""])

        fig("scenarios", "Scenarios (paper Fig. tests): height maps (darker is taller, hatched cells block the "
            "flight altitude), actor trajectories (circle start, square end, footprint at t=0) and the robots of "
            "start configuration 0.")
        fig("results_normalised", "Per-start view reward of each sequential planner divided by the formation's "
            "(paper Fig. results), in both modes.")
        for mode in MODES:
            fig(f"reward_over_time_{mode}", f"R_v(t) over time, {MODE_TITLES[mode]}: mean ± std over starts per planner "
                "(Forest's formation flies 3 robots).")
        fig("scaling", f"Scaling ({_scaling_label(data)}; paper Fig. scale): planning time (left; grey: views "
            "rendered) and view reward (right: total and per robot) vs robots, mean ± std over starts.")
        tv = traj.get("paper")
        if tv is None or "verdict" not in tv:
            verdict = ""
        else:
            n_ok = sum(tv["parts"])
            shown = ("shows the paper's pattern" if tv["verdict"] else "does not show the paper's pattern"
                     if n_ok == 0 else f"shows the paper's pattern only in part ({n_ok} of {len(tv['parts'])} times)")
            verdict = f" **Our figure {shown}:** " + tv["summary"] + "."
        fig("split_trajectory", "Split, Sequential plan (paper Fig. traj): bird's-eye plan with the positions and "
            "camera wedges at t = 2, 9, 14 and each robot's first-person views rendered by our renderer (caption: "
            "share of the image showing each actor). The paper: all robots view both actors at t=2, pairs each "
            "view one actor by t=9, all view both again by t=14." + verdict)
        gifs = [(s, made.get(f"{s}_gif", NOT_RUN)) for s in paper.SCENARIOS if f"{s}_gif" in made]
        if gifs:
            L += ["### Animations (Sequential, paper mode, first start run)", ""]
            for s, p in gifs:
                if p == NOT_RUN or p.startswith("failed"):
                    L += [f"- {s.capitalize()}: {p}"]
                else:
                    L += [f"**{s.capitalize()}**", "", f"![{s} animation]({p})", ""]
            L.append("")
    return "\n".join(L).rstrip() + "\n"
