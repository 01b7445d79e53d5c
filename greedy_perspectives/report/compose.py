"""``REPORT.md`` and ``tables/*.tex`` of a results folder: :func:`write_report`.

:func:`write_report` reads the run files (:mod:`.data`), re-renders what the run files cannot say
(:mod:`.rerender`: the Split views and the own-camera re-scoring), builds the tables
(:mod:`.tables`) and the claims checklist (:mod:`.claims`), makes the figures (:mod:`.plots`)
and composes the Markdown, one function per section in :data:`SECTIONS` order. Everything after
:data:`HEADER_END` is a function of the run files (and scenario files); the header holds the
only things that are not: the command, date, machine, versions and sweep wall time.
"""

from __future__ import annotations

import datetime
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__, paper
from ..files import write_text_atomic
from ..scenario import Scenario
from .altitude import altitude_section
from .claims import (
    BARELY_PCT,
    GAIN_TOL_PP,
    LINEAR_R2,
    SIMILAR_PCT,
    SLOWS_FACTOR,
    VIEW_FRACTION,
    Claim,
    claims,
    claims_table,
)
from .data import MODE_TITLES, MODES, NOT_RUN, ReportData, load_report_data, load_scenarios, scaling_label
from .exact import exact_section
from .limits import limits_cost_table, limits_section, limits_table
from .plots import make_figures
from .prose import deviation_text, scaling_note
from .readme import BLOCK_FILE, readme_block
from .receding import receding_section
from .rerender import Rerenderer, evaluate_rescored, evaluate_traj
from .tables import (
    FORMATION_TOL,
    Cell,
    Table,
    coverage_table,
    deviations_table,
    formation_quirks_table,
    formation_table,
    scaling_table,
    table_i,
    table_ii,
    timing_table,
)

__all__ = ["write_report", "compose", "HEADER_END", "Parts", "SECTIONS"]

#: Marks the end of the header of REPORT.md (everything after it is a function of the run files).
HEADER_END = "<!-- end of header: everything below is computed from the run files -->"


@dataclass
class Parts:
    """Everything the sections of REPORT.md are composed from."""

    data: ReportData
    scenarios: dict[str, Scenario]
    tables: dict[str, Table]  # by key
    cells: dict[str, dict[tuple[str, str], Cell]]  # Table II's cells by mode
    claims: list[Claim]
    traj: dict[str, dict[str, Any]]
    figures: dict[str, str] | None  # name -> path / "not run" / "failed: ..."; None: not made
    sweep_seconds: float | None
    gl: dict[str, Any] | None
    command: str
    command_seconds: float | None = None  # the whole command so far: sweep, report, tables, figures
    altitude: list[str] = field(default_factory=list)  # the altitude study's section (report/altitude.py)
    out: Path | None = None  # the results folder (the exact study's files under out/exact)
    total_run_s: float = field(init=False)  # planning time of the runs made (not those taken from one)
    derived_runs: int = field(init=False)  # team sizes taken from a whole-team run (``derived_from``)

    def __post_init__(self) -> None:
        made = [r for r in self.data.runs if not r.get("derived_from")]
        self.total_run_s = sum(float(r["seconds"].get("total", 0.0)) for r in made)
        self.derived_runs = len(self.data.runs) - len(made)

    @property
    def total_text(self) -> str:
        """:attr:`total_run_s` in words, saying what it leaves out."""
        if not self.derived_runs:
            return f"{self.total_run_s:.1f} s"
        return (f"{self.total_run_s:.1f} s (the {self.derived_runs} team sizes taken from a whole-team scaling run "
                "are timed inside that run, so they are not added again)")

    @property
    def wall(self) -> str:
        """The sweep's wall time and, when known, the whole command's (sweep, report and figures)."""
        s, c = self.sweep_seconds, self.command_seconds
        sweep = NOT_RUN if s is None else f"{_minutes(s)} for the sweep"
        return sweep if c is None else f"{_minutes(c)} in all ({sweep}; the rest: report, tables and figures)"


def _minutes(s: float) -> str:
    return f"{s:.1f} s" if s < 60 else f"{s:.1f} s ({s / 60:.1f} min)"


# ----------------------------------------------------------------------------------------------
# Header: how the report was produced (the only lines not computed from the run files)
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


def machine_text(gl: dict[str, Any] | None) -> str:
    """This machine and, when known, the OpenGL renderer that re-rendered (REPORT.md's header)."""
    return _machine() + (f"; OpenGL: {gl.get('renderer')} ({gl.get('backend')})" if gl else "")


def _header(p: Parts) -> list[str]:
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    versions = sorted({str(r.get("version", "?")) for r in p.data.runs})
    return ["# Reproduction report: Greedy Perspectives (multi-drone view planning)", "",
            f"- **Produced by:** `{p.command}`",
            f"- **Date:** {now}",
            f"- **Machine:** {machine_text(p.gl)}",
            f"- **Versions:** {_versions()}; run files written by version(s) {', '.join(versions) or NOT_RUN}",
            f"- **Wall time:** {p.wall}",
            "", HEADER_END, ""]


# ----------------------------------------------------------------------------------------------
# Sections (each returns its lines)
# ----------------------------------------------------------------------------------------------

_COL_NAME = {"formation": "Formation", "nocol": "Seq. w/o", "sequential": "Sequential"}


def _glance_authors(p: Parts) -> str:
    targeted = [(k, c) for k, c in p.cells["authors-code"].items() if c.met is not None]
    missed = [(k, c) for k, c in targeted if not c.met]
    if not targeted:
        return f"- authors-code mode: {NOT_RUN}."
    return (f"- **authors-code mode** (their code, quirks included) meets its target in {len(targeted) - len(missed)} "
            f"of {len(targeted)} Table II cells (formation within {100 * FORMATION_TOL:g}%, means within the "
            "paper's ± band)." + ("" if not missed else " **Missed:** " + "; ".join(
                f"{k[0].capitalize()} {_COL_NAME[k[1]]} {c.ours:.1f} vs {c.paper:.0f}"
                + ("" if c.paper_std is None else f" ± {c.paper_std:.0f}") for k, c in missed) + "."))


def _glance_paper(p: Parts) -> str:
    pc = p.cells["paper"]
    pr = [f"{s.capitalize()} ×{pc[(s, 'sequential')].ratio:.3f}" for s in paper.SCENARIOS
          if pc[(s, "sequential")].ours is not None]
    pf = [f"{s.capitalize()} ×{pc[(s, 'formation')].ratio:.3f}" for s in paper.SCENARIOS
          if pc[(s, "formation")].ours is not None]
    return ("- **paper mode** (the paper's method, our headline): Sequential ours/paper " +
            (", ".join(pr) if pr else NOT_RUN) + "; Formation ours/paper " + (", ".join(pf) if pf else NOT_RUN) + ".")


def _at_a_glance(p: Parts) -> list[str]:
    L = ["## At a glance", ""]
    L.append(f"- {len(p.data.runs)} run files under `runs/` (" +
             ", ".join(f"{g}: {n}" for g, n in p.data.groups().items()) + "); the sum of their planning times is "
             f"{p.total_text}.")
    L += [_glance_authors(p), _glance_paper(p)]
    fails = [c for c in p.claims if c.holds is False]
    holds = [c for c in p.claims if c.holds]
    nr = [c for c in p.claims if c.holds is None]
    L.append(f"- Claims: {len(holds)} hold, {len(fails)} do not hold, {len(nr)} not run or not enough runs to judge "
             "(checks over both modes, see below).")
    for c in fails:
        L.append(f"  - **Does not hold ({MODE_TITLES[c.mode]}):** {paper.CLAIMS[c.key]} Ours: {c.ours}.")
    return L + [""]


def _runs_found(p: Parts) -> list[str]:
    return ["## Runs found", "", p.tables["coverage"].markdown(), "",
            "Starts are the authors' 10 start configurations (`starts.csv`); a cell with fewer starts than 10 "
            "says `(n=...)`. LaTeX versions of every table are in `tables/`.", ""]


def _table_i(p: Parts) -> list[str]:
    return ["## Table I: scenarios", "", p.tables["table1_scenarios"].markdown(), ""]


def _table_ii(p: Parts) -> list[str]:
    return ["## Table II: per-robot view reward", "",
            "Per-robot view reward = mean over time steps of R_v(t) divided by the number of robots (Forest: 2 "
            "for both planners); mean ± population std over the start configurations; r_c = robots of the "
            "planner without constraints that share a cell with another robot at some step, mean per run. "
            "Each cell shows ours, the paper's value and the ratio ours/paper.", "",
            "### authors-code mode: what matching the published numbers looks like", "",
            "The authors' code with all its deviations from the paper switched on (see *Why our numbers differ*). "
            f"Targets: formation within {100 * FORMATION_TOL:g}% of the published value, sequential means within the "
            "published ± band; ✅ meets, ❌ misses.", "", p.tables["table2_authors-code"].markdown(), "",
            "### paper mode: the paper's method done right (our headline)", "", p.tables["table2_paper"].markdown(), ""]


def _claims(p: Parts) -> list[str]:
    L = ["## The paper's claims", "",
         f"Thresholds: *similar* = within ±{SIMILAR_PCT:g}% of the formation; *barely change* = Sequential within "
         f"±{BARELY_PCT:g}% of Seq. w/o inter-robot; a quoted gain (13.9%, 18%) is reproduced when ours is within "
         f"±{GAIN_TOL_PP:g} percentage points and has the same sign; *nearly linear* = R² ≥ {LINEAR_R2:g}; *slows "
         f"substantially* = the first robot costs ≥ {SLOWS_FACTOR:g}× the mean time each later robot adds; a robot "
         f"*views* an actor when ≥ {100 * VIEW_FRACTION:g}% of its image shows it. The scaling runs exist in "
         "paper mode only.", "", p.tables["claims"].markdown(), ""]
    fails = [c for c in p.claims if c.holds is False]
    if fails:
        L += ["**Claims that do not hold:**", ""]
        L += [f"- {paper.CLAIMS[c.key]} ({MODE_TITLES[c.mode]}) — ours: {c.ours}; paper: {c.paper}." for c in fails]
        L.append("")
    return L


def _why_differ(p: Parts) -> list[str]:
    return (["## Why our numbers differ from the published ones", "",
             "Each systematic difference between the paper's method and the authors' code (REFERENCE.md), and what "
             "it does to the numbers here:", ""]
            + deviation_text(p.data, p.scenarios) + [""]
            + ["Each effect isolated (Sequential, mean per-robot view reward over the starts run; Δ vs paper mode):",
               "", p.tables["deviations"].markdown(), "",
               "The *sum of the four* adds the four single effects; comparing it with *authors-code (all)* shows "
               "how much the effects interact.", "",
               "The formation baseline, each of its two deviations alone (per-robot view reward; Δ vs paper mode):",
               "", p.tables["formation_quirks"].markdown(), ""])


def _notes(p: Parts) -> list[str]:
    L = ["## Notes on the results", ""]
    pc, ac = p.cells["paper"], p.cells["authors-code"]
    fr = [(s, pc[(s, "formation")], pc[(s, "sequential")]) for s in paper.SCENARIOS
          if pc[(s, "formation")].ours is not None]
    if fr:
        above = [s.capitalize() for s, f, q in fr if q.ours is not None and f.ours > q.ours]  # type: ignore[operator]
        L.append("- **The formation baseline done as the paper describes is much stronger than the published one.** "
                 "Paper-mode Formation / published: " + ", ".join(f"{s.capitalize()} ×{f.ratio:.3f}" for s, f, _ in fr)
                 + ". It beats our Sequential planner in " + (", ".join(above) if above else "no scenario")
                 + " — this is why the paper-mode claims about Formation fail. It ignores the motion model and all "
                 "collisions (table below), so it is optimistic, as the paper says.")
    L += ["", p.tables["formation"].markdown(), ""]
    rc = [(s, pc[(s, "rc")], ac[(s, "rc")]) for s in paper.SCENARIOS if pc[(s, "rc")].ours is not None
          and ac[(s, "rc")].ours is not None]
    if rc:
        L.append("- **Collision rate r_c of Seq. w/o inter-robot**, paper mode / authors-code mode / published: " +
                 ", ".join(f"{s.capitalize()} {p_.ours:.1f} / {a_.ours:.1f} / {p_.paper:g}" for s, p_, a_ in rc) +
                 ". r_c differs between the modes; which quirk changes it is not isolated here (the quirk runs use "
                 "the constrained planner).")
        L.append("")
    return L


def _timing(p: Parts) -> list[str]:
    scaling = p.tables["scaling"]
    return ["## Timing", "", f"- Wall time: {p.wall}.",
            f"- Sum of the per-run planning times in the run files: {p.total_text}.", "",
            f"### Scaling ({scaling_label(p.data)})", "",
            scaling.markdown() if scaling.rows else f"Scaling: {NOT_RUN}.", "", scaling_note(p.data), "",
            "<details><summary>Per-run planning times (every group)</summary>", "", p.tables["timing"].markdown(), "",
            "</details>", ""]


def _figure(made: dict[str, str], name: str, caption: str) -> list[str]:
    """An embedded figure with its caption, or the caption and why it is missing."""
    path = made.get(name, NOT_RUN)
    if path == NOT_RUN or path.startswith("failed"):
        return [f"*{caption}* — {path}.", ""]
    return [f"![{name}]({path})", "", f"*{caption}*", ""]


def _traj_verdict_text(p: Parts) -> str:
    tv = p.traj.get("paper")
    if tv is None or "verdict" not in tv:
        return ""
    n_ok = sum(tv["parts"])
    shown = ("shows the paper's pattern" if tv["verdict"] else "does not show the paper's pattern"
             if n_ok == 0 else f"shows the paper's pattern only in part ({n_ok} of {len(tv['parts'])} times)")
    return f" **Our figure {shown}:** " + tv["summary"] + "."


def _animations(made: dict[str, str]) -> list[str]:
    gifs = [(s, made.get(f"{s}_gif", NOT_RUN)) for s in paper.SCENARIOS if f"{s}_gif" in made]
    if not gifs:
        return []
    L = ["### Animations (Sequential, paper mode, first start run)", ""]
    for s, path in gifs:
        if path == NOT_RUN or path.startswith("failed"):
            L += [f"- {s.capitalize()}: {path}"]
        else:
            L += [f"**{s.capitalize()}**", "", f"![{s} animation]({path})", ""]
    return L + [""]


def _figures(p: Parts) -> list[str]:
    L = ["## Figures", ""]
    made = p.figures
    if made is None:
        return L + ["Figures not made (`--no-figures`).", ""]
    L += _figure(made, "scenarios", "Scenarios (paper Fig. tests): height maps (darker is taller, hatched cells block "
                 "the flight altitude), actor trajectories (circle start, square end, footprint at t=0) and the "
                 "robots of start configuration 0.")
    L += _figure(made, "results_normalised", "Per-start view reward of each sequential planner divided by the "
                 "formation's (paper Fig. results), in both modes.")
    for mode in MODES:
        L += _figure(made, f"reward_over_time_{mode}", f"R_v(t) over time, {MODE_TITLES[mode]}: mean ± std over "
                     "starts per planner (Forest's formation flies 3 robots).")
    L += _figure(made, "scaling", f"Scaling ({scaling_label(p.data)}; paper Fig. scale): planning time (left; grey: "
                 "views rendered) and view reward (right: total and per robot) vs robots, mean ± std over starts.")
    L += _figure(made, "split_trajectory", "Split, Sequential plan (paper Fig. traj): bird's-eye plan with the "
                 "positions and camera wedges at t = 2, 9, 14 and each robot's first-person views rendered by our "
                 "renderer (caption: share of the image showing each actor). The paper: all robots view both actors "
                 "at t=2, pairs each view one actor by t=9, all view both again by t=14." + _traj_verdict_text(p))
    return L + _animations(made)


def _altitude(p: Parts) -> list[str]:
    return p.altitude


def _limits(p: Parts) -> list[str]:
    return limits_section(p.data)


def _exact(p: Parts) -> list[str]:
    return exact_section(p.out)


def _receding(p: Parts) -> list[str]:
    return receding_section(p.out)


#: The sections of REPORT.md after the header, in order.
SECTIONS: tuple[Callable[[Parts], list[str]], ...] = (
    _at_a_glance, _runs_found, _table_i, _table_ii, _claims, _why_differ, _notes, _limits, _exact, _altitude,
    _receding, _timing, _figures)


def compose(p: Parts) -> str:
    """The Markdown of REPORT.md: the header, then every section of :data:`SECTIONS`."""
    L = _header(p)
    for section in SECTIONS:
        L += section(p)
    return "\n".join(L).rstrip() + "\n"


# ----------------------------------------------------------------------------------------------
# The report
# ----------------------------------------------------------------------------------------------


def _tables(data: ReportData, scenarios: dict[str, Scenario], t2: dict[str, Table], cl: list[Claim],
            rescored: dict[str, list[float] | str]) -> list[Table]:
    """Every table, in the order their LaTeX files are written."""
    return [coverage_table(data), table_i(scenarios), t2["authors-code"], t2["paper"], claims_table(cl),
            deviations_table(data, rescored), formation_quirks_table(data), formation_table(data),
            timing_table(data), scaling_table(data), limits_table(data), limits_cost_table(data)]


def write_report(out: str | os.PathLike, figures: bool = True, sweep_seconds: float | None = None,
                 progress: Callable[[str], None] | None = None, command: str | None = None,
                 backend: str | None = None, started: float | None = None) -> Path:
    """Write ``<out>/REPORT.md``, ``<out>/README-block.md``, ``<out>/tables/*.tex`` and (if
    ``figures``) ``<out>/figures/`` from the run files under ``<out>/runs``; returns the path of
    REPORT.md. ``sweep_seconds``: the sweep's wall time for the header; ``command``: the command
    line it names (default: this process's); ``progress``: called with a line per step;
    ``backend``: the GL backend of the re-rendering (:class:`~.rerender.Rerenderer`; None: the
    renderer's default); ``started``: the ``time.perf_counter()`` at which the command began, for
    the header's whole-command wall time."""
    out = Path(out)
    say = progress or (lambda m: None)
    data = load_report_data(out)
    say(f"report: {len(data.runs)} run files")
    scenarios = load_scenarios()
    rr = Rerenderer(backend)
    try:
        traj = evaluate_traj(data, scenarios, rr)
        rescored = evaluate_rescored(data, scenarios, rr, say)
        t2 = {m: table_ii(data, m) for m in MODES}
        cl = claims(data, traj)
        tables = _tables(data, scenarios, {m: t for m, (t, _) in t2.items()}, cl, rescored)
        for t in tables:
            write_text_atomic(out / "tables" / f"{t.key}.tex", t.latex())
        made = make_figures(out, data, scenarios, rr, traj, say) if figures else None
        gl = rr.gl_info
    finally:
        rr.close()
    altitude = altitude_section(out, figures)
    parts = Parts(data, scenarios, {t.key: t for t in tables}, {m: c for m, (_, c) in t2.items()}, cl, traj, made,
                  sweep_seconds, gl, command or _command(out, figures),
                  None if started is None else time.perf_counter() - started, altitude, out)
    path = out / "REPORT.md"
    write_text_atomic(path, compose(parts))
    write_text_atomic(out / BLOCK_FILE, readme_block(parts, machine_text(gl)))
    return path
