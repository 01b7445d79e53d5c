"""report.compose: REPORT.md and tables/ from a real (tiny) sweep (Split, start configurations 0
and 1), every number checked against the run files; and the report of an empty folder."""

from __future__ import annotations

import json
import re
import shutil
import statistics
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives import paper
from greedy_perspectives.report import HEADER_END, NOT_RUN, write_report
from greedy_perspectives.report.claims import MIN_STARTS, TOO_FEW
from greedy_perspectives.runs import Task, reproduce_tasks
from tests.report_support import record, swept

EXPECTED_TABLES = {"coverage", "table1_scenarios", "table2_authors-code", "table2_paper", "claims", "deviations",
                   "timing", "scaling", "limits", "limits_cost"}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A results folder of every reproduce run for Split on starts 0 and 1 (no scaling runs)."""
    return swept(tmp_path_factory, "report-split-0-1", reproduce_tasks(["split"], [0, 1], scaling=False))


@pytest.fixture(scope="module")
def report(results):
    """REPORT.md of :func:`results` without figures, and its text."""
    path = write_report(results, figures=False, sweep_seconds=12.5)
    return path, path.read_text()


def runs(folder: Path, **match) -> list[dict]:
    out = []
    for p in sorted((folder / "runs").glob("*.json")):
        r = json.loads(p.read_text())
        if all(r.get(k) == v for k, v in match.items()):
            out.append(r)
    return sorted(out, key=lambda r: -1 if r["start"] is None else r["start"])


def section(md: str, start: str, end: str = "\n## ") -> str:
    i = md.index(start)
    j = md.find(end, i + len(start))
    return md[i: j if j >= 0 else len(md)]


def row(text: str, first_cell: str) -> list[str]:
    for line in text.splitlines():
        if line.startswith(f"| {first_cell} |"):
            return [c.strip() for c in line.strip().strip("|").split("|")]
    raise AssertionError(f"no row {first_cell!r} in\n{text}")


# ----------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.gl
def test_write_report_returns_report_md_with_every_section(report, results):
    path, md = report
    assert path == Path(results) / "REPORT.md" and path.is_file()
    for heading in ("## At a glance", "## Table I: scenarios", "## Table II: per-robot view reward",
                    "### authors-code mode", "### paper mode", "## The paper's claims",
                    "## Why our numbers differ from the published ones", "## Timing", "## Figures"):
        assert heading in md, heading
    head = md.split(HEADER_END)[0]
    for item in ("Produced by", "Date", "Machine", "Versions", "Wall time:** 12.5 s for the sweep"):
        assert item in head, item


@pytest.mark.slow
@pytest.mark.gl
@pytest.mark.parametrize("mode", ["authors-code", "paper"])
def test_table_ii_split_cells_hold_our_mean_pstdev_the_papers_number_and_the_ratio(report, results, mode):
    md = report[1]
    tab = section(md, f"### {mode} mode", "\n### " if mode == "authors-code" else "\n## ")
    cells = row(tab, "Split")
    P = paper.TABLE_II["split"]
    for col, planner, pm, ps in ((2, "nocol", P.nocol_mean, P.nocol_std), (4, "sequential", P.seq_mean, P.seq_std)):
        vals = [r["per_robot_view_reward"] for r in runs(results, group="main", planner=planner, compat=mode)]
        assert len(vals) == 2
        m, sd = statistics.fmean(vals), statistics.pstdev(vals)
        lines = cells[col].split("<br>")
        assert lines[0] == f"{m:.1f} ± {sd:.1f} (n=2)"
        assert lines[1] == f"paper {pm:.0f} ± {ps:.0f}"
        assert lines[2].startswith(f"×{m / pm:.3f}")
        if mode == "authors-code":  # target: the mean within the paper's band
            assert lines[2].endswith("✅" if abs(m - pm) <= ps else "❌")
        else:
            assert "✅" not in lines[2] and "❌" not in lines[2]
    f = runs(results, group="main", planner="formation", compat=mode)[0]["per_robot_view_reward"]
    lines = cells[1].split("<br>")
    assert lines[:2] == [f"{f:.1f}", f"paper {P.formation:.0f}"]
    assert lines[2].startswith(f"×{f / P.formation:.3f}")
    rc = statistics.fmean(r["collision_rate"] for r in runs(results, group="main", planner="nocol", compat=mode))
    assert cells[3].split("<br>")[0] == f"r_c = {rc:.1f} (n=2)"


@pytest.mark.slow
@pytest.mark.gl
def test_table_ii_rows_without_runs_say_not_run_beside_the_papers_number(report):
    tab = section(report[1], "### paper mode")
    large = row(tab, "Large")
    assert all(c.startswith(NOT_RUN) for c in large[1:])
    assert f"paper {paper.TABLE_II['large'].formation:.0f}" in large[1]
    rr = row(tab, "Round robin: Corridor")
    assert NOT_RUN in rr[4]


@pytest.mark.slow
@pytest.mark.gl
def test_round_robin_row_in_paper_mode_is_computed_from_its_runs(report, results):
    cells = row(section(report[1], "### paper mode"), "Round robin: Split")
    vals = [r["per_robot_view_reward"] for r in runs(results, group="round-robin")]
    assert cells[4].split("<br>")[0] == f"{statistics.fmean(vals):.1f} ± {statistics.pstdev(vals):.1f} (n=2)"


@pytest.mark.slow
@pytest.mark.gl
def test_table_i_comes_from_the_scenario_files_and_matches_the_paper(report):
    tab = section(report[1], "## Table I")
    assert row(tab, "Split")[1:5] == ["4", "2", "15", "yes"]
    assert row(tab, "Forest")[1] == "2 (formation 3)"
    assert row(tab, "Large")[4] == "no"
    for s in paper.SCENARIOS:
        assert row(tab, s.capitalize())[-1] == "yes"


def _tabular_rows(tex: str) -> tuple[int, list[str]]:
    """Column count of the single tabular and its rows (split at top-level \\\\)."""
    m = re.search(r"\\begin\{tabular\}\{([lcr|]+)\}(.*?)\\end\{tabular\}", tex, re.S)
    assert m, tex
    ncols = len(m.group(1).replace("|", ""))
    body, rows, depth, cur, i = m.group(2), [], 0, "", 0
    while i < len(body):
        ch = body[i]
        if ch == "\\" and body[i + 1: i + 2] in ("{", "}", "&", "%", "_", "#", "$"):
            cur += body[i: i + 2]
            i += 2
            continue
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
            assert depth >= 0, "unbalanced braces"
        if depth == 0 and body.startswith("\\\\", i):
            rows.append(cur)
            cur, i = "", i + 2
            continue
        cur += ch
        i += 1
    assert depth == 0, "unbalanced braces"
    rows = [r.replace("\\hline", "").strip() for r in rows]
    return ncols, [r for r in rows if r]


def _top_level_ampersands(s: str) -> int:
    depth = n = 0
    for i, ch in enumerate(s):
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        elif ch == "&" and depth == 0 and (i == 0 or s[i - 1] != "\\"):
            n += 1
    return n


@pytest.mark.slow
@pytest.mark.gl
def test_latex_tables_exist_and_parse_as_tabular_with_consistent_columns(report, results):
    tdir = Path(results) / "tables"
    assert {p.stem for p in tdir.glob("*.tex")} >= EXPECTED_TABLES
    for p in tdir.glob("*.tex"):
        tex = p.read_text()
        assert tex.count(r"\begin{table}") == tex.count(r"\end{table}") == 1
        ncols, rows = _tabular_rows(tex)
        assert rows, p.name
        for r in rows:
            assert _top_level_ampersands(r) == ncols - 1, (p.name, r)
        assert "±" not in tex and "×" not in tex and "✅" not in tex  # unicode turned into LaTeX
    t2 = (tdir / "table2_paper.tex").read_text()
    assert r"\shortstack{" in t2 and r"$\pm$" in t2


@pytest.mark.slow
@pytest.mark.gl
def test_claims_checklist_marks_every_claim_holds_does_not_hold_or_not_run(report, results):
    tab = section(report[1], "## The paper's claims")
    lines = [ln for ln in tab.splitlines() if ln.startswith("| ") and not ln.startswith("| Verdict")]
    assert len(lines) == 2 * 6 + 3 + 2  # six claims in both modes, three scaling claims, Fig. traj in both
    for ln in lines:
        assert re.match(r"\| (✅ holds|❌ does not hold|⬜ not run|🔸 not enough runs to judge) \|", ln), ln
    # claims needing Merge/Corridor/Forest or the scaling runs are "not run" here
    gain = [ln for ln in lines if paper.CLAIMS["gain"] in ln]
    assert len(gain) == 2 and all("⬜ not run" in ln for ln in gain)
    assert all("⬜ not run" in ln for ln in lines if paper.CLAIMS["linear"] in ln)
    # the constraint claim on Split, recomputed from the run files
    for mode in ("authors-code", "paper"):
        seq, noc = (statistics.fmean(r["per_robot_view_reward"]
                                     for r in runs(results, group="main", planner=p, compat=mode))
                    for p in ("sequential", "nocol"))
        ln = [x for x in lines if paper.CLAIMS["constraints"] in x and f"| {mode} mode |" in x][0]
        n = len(runs(results, group="main", planner="sequential", compat=mode))
        expected = ("✅ holds" if abs(seq / noc - 1) <= 0.02 else "❌ does not hold") if n >= MIN_STARTS else TOO_FEW
        assert ln.startswith(f"| {expected} |")
        assert f"Split {100 * (seq / noc - 1):+.1f}%" in ln
    inter = sum(r["inter_robot_collisions"] for r in runs(results, planner="sequential", compat="paper", group="main"))
    inter += sum(r["inter_robot_collisions"] for r in runs(results, group="round-robin"))
    ln = [x for x in lines if paper.CLAIMS["no_collisions"] in x and "| paper mode |" in x][0]
    assert ln.startswith("| ✅ holds |" if inter == 0 else "| ❌ does not hold |")


@pytest.mark.slow
@pytest.mark.gl
def test_claims_that_do_not_hold_are_listed_plainly(report):
    md = report[1]
    claims = section(md, "## The paper's claims").splitlines()
    n_fail = len([ln for ln in claims if ln.startswith("| ❌ does not hold")])
    glance = section(md, "## At a glance")
    assert glance.count("**Does not hold (") == n_fail
    if n_fail:
        assert "**Claims that do not hold:**" in md


@pytest.mark.slow
@pytest.mark.gl
def test_deviation_table_recomputes_h_plus_1_averaging_from_view_reward_lists(report, results):
    cells = row(section(report[1], "## Why our numbers differ"), "Split")
    base = runs(results, group="main", planner="sequential", compat="paper")
    b = float(np.mean([r["per_robot_view_reward"] for r in base]))
    # numpy's summation order, as the report's: Split's H+1 ratio is exactly 15/16 (-6.25%), so a
    # different float rounding of the same sums can flip the printed -6.2% / -6.3%
    h1 = float(np.mean([np.sum(r["view_reward"]) / (len(r["view_reward"]) + 1) / r["robots_counted"] for r in base]))
    assert cells[1] == f"{b:.1f} (n=2)"
    assert cells[2].split("<br>") == [f"{h1:.1f} (n=2)", f"Δ {h1 - b:+.1f} ({100 * (h1 / b - 1):+.1f}%)"]
    st = statistics.fmean(r["per_robot_view_reward"] for r in runs(results, compat="authors-stationary"))
    assert cells[3].split("<br>")[0] == f"{st:.1f} (n=2)"
    fa = runs(results, planner="formation", compat="authors-code")[0]["per_robot_view_reward"]
    fp = runs(results, planner="formation", compat="paper")[0]["per_robot_view_reward"]
    assert cells[-2] == f"{fp:.1f}" and cells[-1].split("<br>")[0] == f"{fa:.1f}"
    assert row(section(report[1], "## Why our numbers differ"), "Large")[1] == NOT_RUN


@pytest.mark.slow
@pytest.mark.gl
def test_missing_scaling_runs_say_not_run(report):
    md = report[1]
    assert f"Scaling: {NOT_RUN}." in section(md, "## Timing")
    assert row(section(md, "## Runs found"), "Large")[1] == NOT_RUN


@pytest.mark.slow
@pytest.mark.gl
def test_tables_are_identical_between_two_calls_on_the_same_run_files(results, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(Path(results) / "runs", copy / "runs")
    write_report(copy, figures=False, sweep_seconds=1.0)
    first = {p.name: p.read_bytes() for p in (copy / "tables").glob("*.tex")}
    md1 = (copy / "REPORT.md").read_text()
    write_report(copy, figures=False, sweep_seconds=99.0)
    second = {p.name: p.read_bytes() for p in (copy / "tables").glob("*.tex")}
    md2 = (copy / "REPORT.md").read_text()
    assert first == second
    table_lines = lambda md: [ln for ln in md.split(HEADER_END)[1].splitlines() if ln.startswith("|")]  # noqa: E731
    assert table_lines(md1) == table_lines(md2)
    body = lambda md: md.split(HEADER_END)[1].replace("99.0 s (1.6 min) for the sweep", "1.0 s for the sweep")  # noqa: E731
    assert body(md1) == body(md2)


def test_empty_results_folder_gives_a_report_of_not_run_cells(tmp_path):
    path = write_report(tmp_path, figures=False)
    md = path.read_text()
    tab = section(md, "### authors-code mode", "\n### ")
    for s in paper.SCENARIOS:
        assert all(c.startswith(NOT_RUN) for c in row(tab, s.capitalize())[1:])
    assert "⬜ not run" in md and "✅ holds" not in md
    assert (tmp_path / "tables" / "table2_paper.tex").is_file()


@pytest.mark.slow
@pytest.mark.gl
def test_scaling_table_and_claims_come_from_the_scaling_runs(results, tmp_path_factory, tmp_path):
    tasks = [Task("split", "sequential", k, "paper", robots=n, fresh_cache=True, group="scaling")
             for n in (1, 2, 3) for k in (0, 1)]
    scaled = swept(tmp_path_factory, "report-split-scaling", tasks)
    out = tmp_path / "scaled"
    shutil.copytree(Path(results) / "runs", out / "runs")
    for p in (scaled / "runs").iterdir():
        shutil.copy(p, out / "runs" / p.name)
    md = write_report(out, figures=False).read_text()
    tab = section(md, "### Scaling (")
    assert "### Scaling (Split, 1..3 robots)" in tab
    for n in (1, 2, 3):
        rs = [r for r in runs(out, group="scaling") if r["robots"] == n]
        t = [r["seconds"]["total"] for r in rs]
        per = [r["per_robot_view_reward"] for r in rs]
        cells = row(tab, str(n))
        assert cells[1] == "2"
        assert cells[2] == f"{statistics.fmean(t):.2f} ± {statistics.pstdev(t):.2f}"
        assert cells[6] == f"{statistics.fmean(per):.1f} ± {statistics.pstdev(per):.1f}"
    # the scaling claims are judged from these runs (their verdicts on real timings are not known in
    # advance: test_scaling_claims_verdicts_in_report_md_on_constructed_runs fixes them both ways)
    claims = section(md, "## The paper's claims")
    t1 = statistics.fmean(r["seconds"]["total"] for r in runs(out, group="scaling") if r["robots"] == 1)
    t3 = statistics.fmean(r["seconds"]["total"] for r in runs(out, group="scaling") if r["robots"] == 3)
    ln = [x for x in claims.splitlines() if paper.CLAIMS["linear"] in x][0]
    assert f"{t1:.2f} s (1) → {t3:.2f} s (3 robots)" in ln, ln
    ln = [x for x in claims.splitlines() if paper.CLAIMS["slows"] in x][0]
    assert f"first robot {t1:.2f} s" in ln, ln


def _scaling_records(times: list[float], totals: list[float]) -> list[dict]:
    """Scaling runs of Split with 1.. robots, two starts each, mean time ``times[k]`` (s) and mean
    R_v ``totals[k]`` for ``k + 1`` robots (the two starts straddle the means by ±1 %)."""
    out = []
    for k, (t, tot) in enumerate(zip(times, totals)):
        for start, f in ((0, 0.99), (1, 1.01)):
            out.append(record("split", "sequential", "paper", start, group="scaling", per=tot * f / (k + 1),
                              robots=k + 1, mean_view_reward=tot * f,
                              seconds={"total": t * f, "render": 0.0, "build": 0.0, "solve": 0.0}))
    return out


@pytest.mark.parametrize("times, totals, verdict", [
    # time 10 s + 2 s per further robot (linear, first robot 5x the increment); gains 50, 40, 30, 20
    ([10.0, 12.0, 14.0, 16.0, 18.0], [100.0, 150.0, 190.0, 220.0, 240.0], "✅ holds"),
    # time doubling per robot (R² 0.86; first robot 1 s vs mean increment 3.75 s); gains constant
    ([1.0, 2.0, 4.0, 8.0, 16.0], [100.0, 150.0, 200.0, 250.0, 300.0], "❌ does not hold"),
])
def test_scaling_claims_verdicts_in_report_md_on_constructed_runs(tmp_path, times, totals, verdict):
    (tmp_path / "runs").mkdir()
    for i, r in enumerate(_scaling_records(times, totals)):
        (tmp_path / "runs" / f"split-sequential-k{r['robots']:02d}-{i}.json").write_text(json.dumps(r))
    md = write_report(tmp_path, figures=False).read_text()
    claims = section(md, "## The paper's claims")
    for key in ("diminishing", "linear", "slows"):
        ln = [x for x in claims.splitlines() if x.startswith("|") and paper.CLAIMS[key] in x]
        assert len(ln) == 1 and ln[0].startswith(f"| {verdict} |"), (key, ln)


@pytest.mark.slow
@pytest.mark.gl
def test_report_with_figures_embeds_only_existing_images(results, tmp_path):
    out = tmp_path / "fig"
    shutil.copytree(Path(results) / "runs", out / "runs")
    md = write_report(out, figures=True).read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert "figures/results_normalised.png" in links and "figures/split_trajectory.png" in links
    assert "figures/split_sequential.gif" in links
    for link in links:
        p = out / link
        assert p.is_file() and p.stat().st_size > 1000, link
    assert "merge_sequential.gif" not in md  # no Merge runs: no animation
    figs = section(md, "## Figures")
    assert re.search(r"\*\*Our figure (shows the paper's pattern|does not show the paper's pattern|shows the "
                     r"paper's pattern only in part \(\d of 3 times\)):\*\* t=2: ", figs)


def test_sections_come_in_order_after_the_header(tmp_path):
    md = write_report(tmp_path, figures=False).read_text()
    assert md.index(HEADER_END) < md.index("## At a glance")
    assert re.findall(r"^## .*$", md, re.M) == [
        "## At a glance", "## Runs found", "## Table I: scenarios", "## Table II: per-robot view reward",
        "## The paper's claims", "## Why our numbers differ from the published ones", "## Notes on the results",
        "## Who wins under equal limits", "## The exact optimum beside the greedy planners",
        "## Altitude as a decision (issue 16): altitudes 3/5/7 m against fixed 5 m",
        "## Receding-horizon replanning on predicted motion", "## Timing", "## Figures"]
    assert "Figures not made (`--no-figures`)." in md
    assert "Not run (`reproduce --no-altitude`, or run `greedy-perspectives study altitude`)." in md


def test_planning_time_sum_counts_a_derived_team_size_once_inside_its_whole_team_run(tmp_path):
    (tmp_path / "runs").mkdir()
    recs = _scaling_records([10.0, 12.0], [100.0, 150.0])  # 1 and 2 robots, two starts: 9.9 + 10.1 + 11.88 + 12.12 s
    for i, r in enumerate(recs):
        (tmp_path / "runs" / f"split-sequential-k{r['robots']:02d}-{i}.json").write_text(json.dumps(r))
    md = write_report(tmp_path, figures=False).read_text()
    assert "the sum of their planning times is 44.0 s." in md
    for i, r in enumerate(recs):  # now the 1-robot runs say they were taken from the 2-robot runs
        if r["robots"] == 1:
            r = dict(r, derived_from=f"split-sequential-k02-{r['start']}")
        (tmp_path / "runs" / f"split-sequential-k{r['robots']:02d}-{i}.json").write_text(json.dumps(r))
    md = write_report(tmp_path, figures=False).read_text()
    assert ("the sum of their planning times is 24.0 s (the 2 team sizes taken from a whole-team scaling run are "
            "timed inside that run, so they are not added again).") in md
    assert "Sum of the per-run planning times in the run files: 24.0 s (the 2 team sizes" in md
