"""The paper's claims as a checklist: each claim one small check, listed in :data:`CHECKS`.

A check reads the :class:`Evidence` of one mode (Table II's cells, the runs, the scaling rows,
the Fig. "traj" verdict) and returns a :class:`Claim`: the verdict (``✅ holds``, ``❌ does not
hold``, or ``⬜ not run`` when the runs it needs are missing), ours and the paper's numbers as text,
and the criterion. The thresholds below are stated in the report beside the checklist.

A comparison over start configurations (the Table II claims but "no collisions") that any of its
cells backs with fewer than :data:`MIN_STARTS` starts is reported as ``🔸 not enough runs to
judge`` by :func:`claims`, whatever its check found (a one-start demo says nothing about a mean
over ten starts); the check's numbers stay in the row.

Order (the checklist's rows): every per-mode claim in the authors-code mode, then in paper mode,
then the scaling claims (paper mode only: the scaling runs are paper mode), then Fig. "traj" in
both modes; within a phase, the order of :data:`CHECKS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import paper
from .data import MODE_TITLES, MODES, NOT_RUN, Record, ReportData, pct, scaling_rows
from .tables import Cell, Table, table_ii_cells

__all__ = ["Claim", "Evidence", "claims", "claims_table", "CHECKS", "HOLDS", "FAILS", "NOTRUN_MARK",
           "SIMILAR_PCT", "BARELY_PCT", "GAIN_TOL_PP", "LINEAR_R2", "SLOWS_FACTOR", "VIEW_FRACTION",
           "traj_criterion", "MIN_STARTS", "TOO_FEW"]

# Thresholds of the claims checklist (stated in the report).
SIMILAR_PCT = 5.0  # "similar": every planner within +-5% of the formation
BARELY_PCT = 2.0  # "barely change": Sequential within +-2% of Seq. w/o inter-robot
GAIN_TOL_PP = 3.0  # a claimed gain (13.9%, 18%) is reproduced when ours is within +-3 percentage points
LINEAR_R2 = 0.95  # "nearly linear": R^2 of a straight-line fit of time vs robots
SLOWS_FACTOR = 2.0  # "slows substantially": the first robot costs >= 2x the mean later increment
VIEW_FRACTION = 0.005  # a robot "views" an actor when >= 0.5% of its image shows that actor

MIN_STARTS = 3  # a claim about means over starts needs at least 3 starts in every cell it reads

HOLDS, FAILS, NOTRUN_MARK = "✅ holds", "❌ does not hold", "⬜ not run"
TOO_FEW = "🔸 not enough runs to judge"


@dataclass
class Claim:
    """One row of the checklist: claim ``key`` (of :data:`greedy_perspectives.paper.CLAIMS`) in ``mode``."""

    key: str
    mode: str
    status: str  # HOLDS, FAILS or NOTRUN_MARK
    ours: str
    paper: str
    criterion: str

    @property
    def holds(self) -> bool | None:
        """True / False, or None when not run or not enough runs to judge."""
        return None if self.status in (NOTRUN_MARK, TOO_FEW) else self.status == HOLDS


@dataclass
class Evidence:
    """What the checks of one mode read."""

    data: ReportData
    mode: str
    cells: dict[tuple[str, str], Cell]  # Table II's cells of the mode
    scaling: list[dict[str, Any]]  # scaling_rows(data)
    traj: dict[str, Any] | None  # the split_views result of the mode, or None

    def column(self, col: str) -> dict[str, float | None]:
        """Our value of Table II's column ``col`` per scenario (None: not run)."""
        return {s: self.cells[(s, col)].ours for s in paper.SCENARIOS}


def _status(ok: bool | None) -> str:
    return NOTRUN_MARK if ok is None else (HOLDS if ok else FAILS)


def _claim(key: str, ev: Evidence, ok: bool | None, ours: str, paper_text: str, criterion: str) -> Claim:
    return Claim(key, ev.mode, _status(ok), ours, paper_text, criterion)


# ----------------------------------------------------------------------------------------------
# Per-mode claims (Table II)
# ----------------------------------------------------------------------------------------------


def check_gain(ev: Evidence) -> Claim:
    """Sequential beats Formation by 13.9% on average in Merge, Corridor and Forest."""
    seq, form = ev.column("sequential"), ev.column("formation")
    sc3 = paper.SEQ_VS_FORMATION_SCENARIOS
    ok: bool | None
    if all(seq[s] is not None and form[s] for s in sc3):
        gains = {s: seq[s] / form[s] - 1 for s in sc3}  # type: ignore[operator]
        avg = 100 * sum(gains.values()) / len(gains)
        better = sum(g > 0 for g in gains.values())
        ok = better == len(sc3) and abs(avg - paper.SEQ_VS_FORMATION_GAIN_PCT) <= GAIN_TOL_PP
        ours = (f"{avg:+.1f}% on average (" + ", ".join(f"{s.capitalize()} {pct(g)}" for s, g in gains.items())
                + f"); Sequential better in {better}/{len(sc3)}")
    else:
        ok, ours = None, NOT_RUN
    return _claim("gain", ev, ok, ours,
                  f"+{paper.SEQ_VS_FORMATION_GAIN_PCT}% (Table II: {paper.table_ii_gain_pct():+.1f}%)",
                  f"Sequential > Formation in all three and the average within ±{GAIN_TOL_PP:g} points")


def check_forest(ev: Evidence) -> Claim:
    """Sequential beats Formation by 18% in Forest with one robot fewer."""
    seq, form = ev.cells[("forest", "sequential")].ours, ev.cells[("forest", "formation")].ours
    ok: bool | None
    if seq is not None and form:
        g = 100 * (seq / form - 1)
        ok, ours = g > 0 and abs(g - paper.FOREST_GAIN_PCT) <= GAIN_TOL_PP, f"{g:+.1f}%"
    else:
        ok, ours = None, NOT_RUN
    return _claim("forest", ev, ok, ours,
                  f"+{paper.FOREST_GAIN_PCT:g}% (Table II: {paper.table_ii_gain_pct(('forest',)):+.1f}%)",
                  f"Sequential > Formation, within ±{GAIN_TOL_PP:g} points")


def check_similar(ev: Evidence) -> Claim:
    """All planners perform similarly in Split and Large."""
    seq, noc, form = ev.column("sequential"), ev.column("nocol"), ev.column("formation")
    parts, oks = [], []
    for s in paper.SIMILAR_SCENARIOS:
        if form[s] and seq[s] is not None and noc[s] is not None:
            d = [noc[s] / form[s] - 1, seq[s] / form[s] - 1]  # type: ignore[operator]
            oks.append(max(abs(x) for x in d) <= SIMILAR_PCT / 100)
            parts.append(f"{s.capitalize()}: w/o {pct(d[0])}, Seq. {pct(d[1])}")
    ok = all(oks) if len(oks) == len(paper.SIMILAR_SCENARIOS) else None
    T = paper.TABLE_II
    pp = [f"{s.capitalize()}: w/o {pct(T[s].nocol_mean / T[s].formation - 1)}, "
          f"Seq. {pct(T[s].seq_mean / T[s].formation - 1)}" for s in paper.SIMILAR_SCENARIOS]
    return _claim("similar", ev, ok, "; ".join(parts) + " vs Formation" if parts else NOT_RUN,
                  "; ".join(pp) + " vs Formation",
                  f"both sequential planners within ±{SIMILAR_PCT:g}% of Formation in Split and Large")


def check_constraints(ev: Evidence) -> Claim:
    """The inter-robot constraints barely change the reward."""
    seq, noc = ev.column("sequential"), ev.column("nocol")
    parts, diffs = [], []
    for s in paper.SCENARIOS:
        if seq[s] is not None and noc[s]:
            d = seq[s] / noc[s] - 1  # type: ignore[operator]
            diffs.append(d)
            parts.append(f"{s.capitalize()} {pct(d)}")
    ok = None if not diffs else all(abs(d) <= BARELY_PCT / 100 for d in diffs)
    T = paper.TABLE_II
    pd = [f"{s.capitalize()} {pct(T[s].seq_mean / T[s].nocol_mean - 1)}" for s in paper.SCENARIOS]
    return _claim("constraints", ev, ok, ("Sequential vs w/o: " + ", ".join(parts)) if parts else NOT_RUN,
                  "Sequential vs w/o: " + ", ".join(pd),
                  f"|Sequential / Seq. w/o − 1| ≤ {BARELY_PCT:g}% in every scenario run")


def check_collide(ev: Evidence) -> Claim:
    """The planner without inter-robot constraints collides."""
    parts, rcs = [], []
    for s in paper.SCENARIOS:
        c = ev.cells[(s, "rc")]
        if c.ours is not None:
            rcs.append(c.ours)
            parts.append(f"{s.capitalize()} {c.ours:.1f}")
    ok = None if not rcs else all(x > 0 for x in rcs)
    return _claim("collide", ev, ok, ("r_c: " + ", ".join(parts)) if parts else NOT_RUN,
                  "r_c: " + ", ".join(f"{s.capitalize()} {paper.TABLE_II[s].collision_rate:g}"
                                      for s in paper.SCENARIOS),
                  "mean r_c > 0 in every scenario run")


def check_no_collisions(ev: Evidence) -> Claim:
    """The constrained planners (Sequential; in paper mode also round robin) never collide."""
    data, mode = ev.data, ev.mode
    cons: list[Record] = [r for s in paper.SCENARIOS for r in data.main(s, "sequential", mode)]
    if mode == "paper":
        cons += [r for s in paper.SCENARIOS for r in data.get("round-robin", s, "round-robin", "paper")]
    ok: bool | None
    if cons:
        inter = sum(int(r["inter_robot_collisions"]) for r in cons)
        env = sum(int(r["env_collisions"]) for r in cons)
        ok = inter == 0
        ours = (f"{inter} inter-robot collisions in {len(cons)} constrained runs"
                f"{' (Sequential and round robin)' if mode == 'paper' else ''}; {env} environment collisions")
    else:
        ok, ours = None, NOT_RUN
    return _claim("no_collisions", ev, ok, ours, "none (implied: constraints enforced)",
                  "zero inter-robot collisions in every constrained run")


# ----------------------------------------------------------------------------------------------
# Scaling claims (paper mode; the scaling rows)
# ----------------------------------------------------------------------------------------------


def _r2(k: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    """R^2 of a least-squares straight line through ``(k, y)``, and its coefficients (slope first)."""
    c = np.polyfit(k, y, 1)
    r2 = 1 - float(((y - np.polyval(c, k)) ** 2).sum()) / max(float(((y - y.mean()) ** 2).sum()), 1e-300)
    return r2, c


def check_diminishing(ev: Evidence) -> Claim:
    """More robots add reward with diminishing returns (needs >= 3 team sizes)."""
    rows = ev.scaling
    ks = [r["robots"] for r in rows]
    ok: bool | None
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
    return _claim("diminishing", ev, ok, ours, "Fig. scale (no numbers given)",
                  "total reward never drops (>−1% per step) and the later half's mean increment "
                  "< the first half's")


def check_linear(ev: Evidence) -> Claim:
    """Planning time grows nearly linearly with the robots (needs >= 3 team sizes)."""
    rows = ev.scaling
    ks = [r["robots"] for r in rows]
    ok: bool | None
    if len(rows) >= 3:
        k = np.array(ks, dtype=float)
        t = np.array([r["time_mean"] for r in rows])
        r2, c = _r2(k, t)
        ok = r2 >= LINEAR_R2
        tb = np.array([r["solve_mean"] for r in rows])
        r2b, _ = _r2(k, tb)
        views = [r["views_mean"] for r in rows]
        ours = (f"total time: R² = {r2:.3f} of a linear fit ({c[0]:.2f} s per robot), {t[0]:.2f} s ({ks[0]}) → "
                f"{t[-1]:.2f} s ({ks[-1]} robots), i.e. ×{t[-1] / t[0]:.1f} for ×{ks[-1] / ks[0]:.0f} robots; it is "
                f"mostly rendering, and the views rendered grow sub-linearly ({views[0]:,.0f} → {views[-1]:,.0f}); "
                f"build+solve alone: R² = {r2b:.3f}, {tb[0]:.3f} s → {tb[-1]:.3f} s")
    else:
        ok, ours = None, NOT_RUN
    return _claim("linear", ev, ok, ours, "Fig. scale (no numbers given)",
                  f"R² ≥ {LINEAR_R2:g} for a straight line through mean time vs robots")


def check_slows(ev: Evidence) -> Claim:
    """The first robot is much slower than each later one (needs >= 3 team sizes from 1 robot).

    One rule decides: the 1-robot time ``t1 >= SLOWS_FACTOR * mean(later increments)``. When the
    later increments average <= 0 (time stops growing after the first robot) the rule holds because
    growth has slowed completely, not by a special case; a first robot that costs less than twice the
    mean increment fails however the increments are signed."""
    rows = ev.scaling
    ks = [r["robots"] for r in rows]
    ok: bool | None = None
    ours = NOT_RUN
    if len(rows) >= 3:
        t = np.array([r["time_mean"] for r in rows])
        later = float(np.diff(t).mean())
        first_cost = float(t[0]) if ks[0] == 1 else math.nan
        ok = None if ks[0] != 1 else first_cost >= SLOWS_FACTOR * later
        ours = (f"first robot {first_cost:.2f} s; mean increment per later robot {later:.2f} s "
                f"(ratio {first_cost / later:.1f})" if ks[0] == 1 and later > 0 else
                (f"first robot {first_cost:.2f} s; later increments ≤ 0" if ks[0] == 1 else NOT_RUN))
    return _claim("slows", ev, ok, ours, "Fig. scale (no numbers given)",
                  f"the 1-robot time ≥ {SLOWS_FACTOR:g}× the mean time added per further robot")


# ----------------------------------------------------------------------------------------------
# Fig. "traj" (the split_views verdict of the mode)
# ----------------------------------------------------------------------------------------------


def traj_criterion() -> str:
    """The criterion text of the Fig. "traj" claim."""
    return (f"Split, Sequential, start 0: every robot views both actors at t=2 and t=14, and at t=9 each "
            f"robot views exactly one actor, two robots per actor (views: ≥ {100 * VIEW_FRACTION:g}% of the image)")


def check_traj(ev: Evidence) -> Claim:
    """Fig. "traj": the robots split into pairs and join again (verdict of :func:`~.rerender.split_views`)."""
    tv = ev.traj
    if tv is None or "verdict" not in tv:
        note = NOT_RUN if tv is None else tv.get("error", NOT_RUN)
        return Claim("traj", ev.mode, NOTRUN_MARK, note, "Fig. traj", traj_criterion())
    return Claim("traj", ev.mode, _status(tv["verdict"]), tv["summary"], "Fig. traj", traj_criterion())


#: The checklist: phases of (modes, checks), run in this order, each check once per mode.
CHECKS: tuple[tuple[tuple[str, ...], tuple[Callable[[Evidence], Claim], ...]], ...] = (
    (MODES, (check_gain, check_forest, check_similar, check_constraints, check_collide, check_no_collisions)),
    (("paper",), (check_diminishing, check_linear, check_slows)),
    (MODES, (check_traj,)),
)


#: The claims about means over starts: claim key -> (scenarios, Table II columns) it reads.
PER_START_CELLS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "gain": (paper.SEQ_VS_FORMATION_SCENARIOS, ("sequential",)),
    "forest": (("forest",), ("sequential",)),
    "similar": (paper.SIMILAR_SCENARIOS, ("sequential", "nocol")),
    "constraints": (paper.SCENARIOS, ("sequential", "nocol")),
    "collide": (paper.SCENARIOS, ("rc",)),
}


def _enough_starts(c: Claim, ev: Evidence) -> Claim:
    """``c``, or ``c`` marked :data:`TOO_FEW` when a cell it reads has runs from < MIN_STARTS starts."""
    if c.key not in PER_START_CELLS or c.holds is None:
        return c
    scenarios, cols = PER_START_CELLS[c.key]
    ns = [ev.cells[(s, col)].n for s in scenarios for col in cols if ev.cells[(s, col)].ours is not None]
    if not ns or min(ns) >= MIN_STARTS:
        return c
    return Claim(c.key, c.mode, TOO_FEW, f"{c.ours} (from {min(ns)} start(s); at least {MIN_STARTS} needed)",
                 c.paper, c.criterion)


def claims(data: ReportData, traj: dict[str, dict[str, Any]] | None = None) -> list[Claim]:
    """The paper's claims, checked against our runs in each mode where they apply (:data:`CHECKS`);
    a claim about means over starts backed by fewer than :data:`MIN_STARTS` starts is :data:`TOO_FEW`.
    ``traj[mode]``: the :func:`~.rerender.split_views` result (or ``{"error": ...}``) of the mode."""
    rows = scaling_rows(data)
    out: list[Claim] = []
    for modes, checks in CHECKS:
        for mode in modes:
            ev = Evidence(data, mode, table_ii_cells(data, mode), rows, (traj or {}).get(mode))
            out += [_enough_starts(check(ev), ev) for check in checks]
    return out


def claims_table(cl: list[Claim]) -> Table:
    """The checklist as a table, one row per claim in ``cl``."""
    rows = [[c.status, paper.CLAIMS[c.key], MODE_TITLES[c.mode], c.ours, c.paper, c.criterion] for c in cl]
    return Table("claims", "The paper's claims checked against our runs.",
                 ["Verdict", "Claim (paper)", "Mode", "Ours", "Paper", "Criterion"], rows, align="llllll")
