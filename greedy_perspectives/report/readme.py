"""The README's results block: the published figures of README.md, generated from a results folder.

:func:`write_report` writes ``<out>/README-block.md`` (:data:`BLOCK_FILE`) with
:func:`readme_block`: the command, machine and wall time of the report's run, Table II in both
modes (ours / paper), and the sentences of README.md that quote numbers (the range of each
deviation's effect, the formation's gap to the published column, the cost of the constraints,
the claims that do not hold), each computed from the same cells and claims as REPORT.md.
:func:`update_readme` puts that block between :data:`BEGIN` and :data:`END` in README.md, or
checks that it is there unchanged (``greedy-perspectives report readme RESULTS --check``), so
no number in the block is copied by hand.

Ranges are of the per-scenario values as REPORT.md rounds them (one decimal of a percentage):
``"-8.9 % to +6.0 %"``, or one value when they all round alike.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from .. import paper
from ..errors import GreedyPerspectivesError
from ..files import write_text_atomic
from .claims import Claim
from .data import MODE_TITLES, NOT_RUN, ReportData, h1_per_robot, mean_std
from .tables import FORMATION_TOL, Cell

if TYPE_CHECKING:
    from .compose import Parts

__all__ = ["BEGIN", "END", "BLOCK_FILE", "ReadmeError", "readme_block", "splice", "block_of", "update_readme",
           "effect_ranges"]

BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"
#: The block's file in a results folder, written beside REPORT.md.
BLOCK_FILE = "README-block.md"
#: Where the block says it came from (the command that splices it into README.md).
COMMAND = "greedy-perspectives report readme results --write README.md"


class ReadmeError(GreedyPerspectivesError, ValueError):
    """A README without (or with broken) markers, or a results folder without a block."""


# ----------------------------------------------------------------------------------------------
# Numbers (each a function of the run files)
# ----------------------------------------------------------------------------------------------


def _rel(values: list[float], base: float | None) -> float | None:
    """mean(values) / base - 1, or None when either is missing."""
    m, _, n = mean_std(values)
    return None if n == 0 or not base else m / base - 1


def effect_ranges(data: ReportData) -> dict[str, dict[str, float]]:
    """Per scenario run (Table II order), the relative effect (fraction) on the paper-mode
    Sequential mean of each deviation alone (``h1``, ``stationary``, ``camera``, ``start_cells``:
    the deviations table's columns); the gap ``|ours / published - 1|`` of the authors-code
    formation (``formation_gap``) and of the plain-sum criterion alone, without the near-clip view
    (``formation_no_inside``: the authors-formation runs); and the cost of the constraints,
    ``1 - Sequential / Seq. w/o``, the larger of the two modes (``constraints``)."""
    keys = ("h1", "stationary", "camera", "start_cells", "formation_gap", "formation_no_inside", "constraints")
    out: dict[str, dict[str, float]] = {k: {} for k in keys}
    for s in paper.SCENARIOS:
        base_runs = data.main(s, "sequential", "paper")
        base, _, nb = mean_std(float(r["per_robot_view_reward"]) for r in base_runs)
        if nb:
            for key, vals in (("h1", [h1_per_robot(r) for r in base_runs]),
                              ("stationary", data.values("quirks", s, "sequential", "authors-stationary")),
                              ("camera", data.values("quirks", s, "sequential", "authors-camera")),
                              ("start_cells", data.values("quirks", s, "sequential", "authors-start-cells"))):
                rel = _rel(vals, base)
                if rel is not None:
                    out[key][s] = rel
        pub = paper.TABLE_II[s].formation
        for key, group, compat in (("formation_gap", "main", "authors-code"),
                                   ("formation_no_inside", "quirks", "authors-formation")):
            rel = _rel(data.values(group, s, "formation", compat), pub)
            if rel is not None:
                out[key][s] = abs(rel)
        costs = []
        for mode in ("authors-code", "paper"):
            nocol = mean_std(data.values("main", s, "nocol", mode))
            rel = _rel(data.values("main", s, "sequential", mode), nocol[0] if nocol[2] else None)
            if rel is not None:
                costs.append(-rel)
        if costs:
            out["constraints"][s] = max(costs)
    return out


def _pct(x: float) -> str:
    return f"{100 * x:+.1f} %"


def _span(by: dict[str, float]) -> str:
    """``"-8.9 % to +6.0 %"``; one value when min and max round alike."""
    lo, hi = _pct(min(by.values())), _pct(max(by.values()))
    return lo if lo == hi else f"{lo} to {hi}"


# ----------------------------------------------------------------------------------------------
# The block
# ----------------------------------------------------------------------------------------------


def _minutes(s: float) -> str:
    m, sec = divmod(int(round(s)), 60)
    return f"{sec} s" if m == 0 else f"{m} min {sec} s"


def _run_sentence(p: Parts, machine: str) -> str:
    groups = ", ".join(f"{g} {n}" for g, n in p.data.groups().items())
    s, c = p.sweep_seconds, p.command_seconds
    if c is not None:
        wall = f"took **{_minutes(c)}** (the sweep {NOT_RUN if s is None else _minutes(s)})"
    else:
        wall = NOT_RUN if s is None else f"took **{_minutes(s)}** for the sweep"
    return (f"`{p.command}` {wall} on {machine}: {len(p.data.runs)} runs ({groups}); it wrote `REPORT.md` with "
            "every table below computed from the run files, the claims checklist, and figures.")


def _ours_paper(c: Cell, kind: str) -> str:
    if kind == "rc":
        return f"{NOT_RUN} / {c.paper:.1f}" if c.ours is None else f"{c.ours:.1f} / {c.paper:.1f}"
    ref = f"{c.paper:.0f}" + ("" if c.paper_std is None else f" ± {c.paper_std:.0f}")
    if c.ours is None:
        return f"{NOT_RUN} / {ref}"
    ours = f"{c.ours:.1f}" + ("" if c.ours_std is None else f" ± {c.ours_std:.1f}")
    return f"{ours} / {ref}"


def _ours(c: Cell, kind: str) -> str:
    if c.ours is None:
        return NOT_RUN
    if kind in ("formation", "rc") or c.ours_std is None:
        return f"{c.ours:.1f}"
    return f"{c.ours:.1f} ± {c.ours_std:.1f}"


def _table(cells: dict[tuple[str, str], Cell], with_paper: bool) -> list[str]:
    fmt = _ours_paper if with_paper else _ours
    lines = ["| Test | Formation | Seq. w/o inter-robot | r_c | Sequential |", "| --- | --- | --- | --- | --- |"]
    for s in paper.SCENARIOS:
        lines.append(f"| {s.capitalize()} | " + " | ".join(
            fmt(cells[(s, k)], k) for k in ("formation", "nocol", "rc", "sequential")) + " |")
    return lines


def _targets(cells: dict[tuple[str, str], Cell]) -> str:
    targeted = [c for c in cells.values() if c.met is not None]
    met = sum(bool(c.met) for c in targeted)
    if not targeted:
        return f"targets {NOT_RUN}"
    return (f"{'all' if met == len(targeted) else met} {'' if met == len(targeted) else 'of '}{len(targeted)} "
            f"cells meet their targets (formation within {100 * FORMATION_TOL:g} %, sequential means within the "
            "paper's ± band)")


def _effects(data: ReportData) -> str:
    e = effect_ranges(data)
    parts = []
    if e["h1"]:
        parts.append(f"the authors' H + 1 averaging alone moves their sequential numbers by {_span(e['h1'])}")
    if e["camera"]:
        parts.append(f"their state-keyed view cache (robot 0's tilt reused) by {_span(e['camera'])}")
    if e["stationary"]:
        parts.append(f"the `dx + dy == 0` stationary bug by {_span(e['stationary'])}")
    if e["start_cells"]:
        parts.append(f"reserving the start cells at every step by {_span(e['start_cells'])}")
    text = ("The report isolates each deviation: " + "; ".join(parts) + ".") if parts else ""
    gaps = []
    for key, what in (("formation_gap", "the authors-code formation"),
                      ("formation_no_inside",
                       "the plain-sum criterion alone (no near-clip view from inside obstacles)")):
        by = e[key]
        if by:
            worst = max(by, key=lambda k: by[k])
            gaps.append(f"{what} within {100 * by[worst]:.1f} % (most: {worst.capitalize()}, of {len(by)} "
                        "scenarios run)")
    if gaps:
        text += " Against the published Formation column: " + "; ".join(gaps) + "."
    if e["constraints"]:
        cost = max(e["constraints"].values())
        text += f" Constraints never cost more than {100 * max(0.0, cost):.1f} % of view reward."
    return text.strip()


def _formation_vs_sequential(cells: dict[tuple[str, str], Cell]) -> str:
    run = [s for s in paper.SCENARIOS if cells[(s, "formation")].ours is not None
           and cells[(s, "sequential")].ours is not None]
    if not run:
        return ""
    above = [s.capitalize() for s in run if cells[(s, "formation")].ours > cells[(s, "sequential")].ours]  # type: ignore[operator]
    where = ("every scenario run" if len(above) == len(run) else ", ".join(above) if above else "no scenario")
    return f"In paper mode the formation done as the paper says beats the sequential planner in {where}."


def _claims_sentence(cl: list[Claim], mode: str) -> str:
    judged = [c for c in cl if c.mode == mode and c.holds is not None]
    if not judged:
        return f"Claims in {MODE_TITLES[mode]}: {NOT_RUN} or not enough runs to judge."
    fails = [c for c in judged if not c.holds]
    text = f"In {MODE_TITLES[mode]} {len(judged) - len(fails)} of the {len(judged)} claims judged hold"
    if not fails:
        return text + "."
    return text + "; these do not: " + "; ".join(f"*{paper.CLAIMS[c.key]}* (ours: {c.ours})" for c in fails) + "."


def readme_block(p: Parts, machine: str) -> str:
    """The README's results block of a report's :class:`~.compose.Parts`, markers included;
    ``machine``: the machine the runs were made on, in words."""
    ac, pc = p.cells["authors-code"], p.cells["paper"]
    n = max([c.n for c in list(ac.values()) + list(pc.values())] + [0])
    L = [BEGIN, f"<!-- generated by `{COMMAND}` from results/{BLOCK_FILE} (written by `make reproduce`); "
                "do not edit by hand -->", "",
         _run_sentence(p, machine) + f" Per-robot view reward, mean ± pstdev over {n} starts (ours / paper):", "",
         "**`authors-code` mode** — the authors' C++ code, quirks included ([docs/fidelity.md](docs/fidelity.md)): "
         + _targets(ac) + ".", ""]
    L += _table(ac, with_paper=True)
    L += ["", "**`paper` mode** — the paper's method done right (our headline): per-robot means over H steps (not "
          "H + 1), each robot's own camera, the stationary reward for \"no translation\", and the formation as the "
          "paper describes it (every group oriented, jointly maximising the view reward).", ""]
    L += _table(pc, with_paper=False)
    prose = [_effects(p.data), _formation_vs_sequential(pc), _claims_sentence(p.claims, "authors-code"),
             _claims_sentence(p.claims, "paper")]
    L += ["", " ".join(x for x in prose if x), END]
    return "\n".join(L) + "\n"


# ----------------------------------------------------------------------------------------------
# README.md
# ----------------------------------------------------------------------------------------------


def block_of(text: str, where: str = "README.md") -> tuple[int, int]:
    """The span ``(start, end)`` of the block in ``text``, markers included; :class:`ReadmeError`
    unless there is exactly one :data:`BEGIN` followed by one :data:`END`."""
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i or text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ReadmeError(f"{where}: expected one '{BEGIN}' line followed by one '{END}' line "
                          "(put them where the results block goes)")
    return i, j + len(END) + (1 if text[j + len(END): j + len(END) + 1] == "\n" else 0)


def splice(text: str, block: str, where: str = "README.md") -> str:
    """``text`` with its block (:func:`block_of`) replaced by ``block``."""
    i, j = block_of(text, where)
    return text[:i] + block + text[j:]


def update_readme(results: str | os.PathLike, readme: str | os.PathLike, write: bool) -> bool:
    """Whether ``readme``'s block equals ``<results>/README-block.md``; with ``write``, make it so
    (README.md rewritten atomically only when it differs). :class:`ReadmeError` when the results
    folder has no block (rerun ``reproduce`` on it: it resumes and rewrites the report) or the
    README has no markers."""
    src = Path(results) / BLOCK_FILE
    if not src.is_file():
        raise ReadmeError(f"{src}: no README block; run `greedy-perspectives reproduce --out {results}` (it "
                          "resumes: only missing runs are planned, then the report and this block are written)")
    block, path = src.read_text(), Path(readme)
    text = path.read_text()
    new = splice(text, block, str(path))
    if new == text:
        return True
    if write:
        write_text_atomic(path, new)
    return False
