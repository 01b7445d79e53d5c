"""report.readme: README.md's results block from a results folder of synthetic run records
(Merge and Corridor, both modes, the quirk runs), every number checked against values computed
here by hand; ``report readme --write`` / ``--check`` on a README with markers."""

from __future__ import annotations

import json
import os
import statistics

import pytest
from click.testing import CliRunner

from greedy_perspectives import paper
from greedy_perspectives.cli import cli
from greedy_perspectives.report import write_report
from greedy_perspectives.report.data import NOT_RUN, ReportData
from greedy_perspectives.report.readme import BEGIN, BLOCK_FILE, END, ReadmeError, effect_ranges, splice
from tests.report_support import record

M, C = paper.TABLE_II["merge"], paper.TABLE_II["corridor"]
SEQ_MERGE = {"authors-code": [M.seq_mean - 2.0, M.seq_mean + 2.0], "paper": [1300.0, 1320.0]}
NOCOL_MERGE = {"authors-code": [M.nocol_mean + 3.0, M.nocol_mean + 5.0], "paper": [1311.0, 1313.0]}
SEQ_CORR = {"authors-code": [C.seq_mean + C.seq_std + 1.0] * 2, "paper": [2000.0, 2000.0]}  # misses its band
NOCOL_CORR = {"authors-code": [C.seq_mean + C.seq_std + 1.0] * 2, "paper": [2014.0, 2014.0]}  # cost 0.7 %
FORM = {("merge", "paper"): 1400.0, ("merge", "authors-code"): M.formation * 1.005,
        ("corridor", "paper"): 1900.0, ("corridor", "authors-code"): C.formation * 0.998}
QUIRKS = {("merge", "authors-camera"): [1310.0 * 0.911] * 2, ("corridor", "authors-camera"): [2120.0, 2120.0],
          ("merge", "authors-stationary"): [1310.0 * 0.999] * 2, ("corridor", "authors-stationary"): [1998.0] * 2}


def _runs() -> list[dict]:
    runs = []
    for s, seq, noc in (("merge", SEQ_MERGE, NOCOL_MERGE), ("corridor", SEQ_CORR, NOCOL_CORR)):
        for mode in ("authors-code", "paper"):
            runs += [record(s, "sequential", mode, k, per=v) for k, v in enumerate(seq[mode])]
            runs += [record(s, "nocol", mode, k, per=v, collision_rate=0.5 * k) for k, v in enumerate(noc[mode])]
            runs.append(record(s, "formation", mode, None, per=FORM[(s, mode)]))
    for (s, compat), vals in QUIRKS.items():
        runs += [record(s, "sequential", compat, k, group="quirks", per=v) for k, v in enumerate(vals)]
    return runs


@pytest.fixture
def results(tmp_path):
    """A results folder of :func:`_runs` after write_report (no figures; 472 s sweep)."""
    out = tmp_path / "results"
    (out / "runs").mkdir(parents=True)
    for i, r in enumerate(_runs()):
        (out / "runs" / f"run-{i:02d}.json").write_text(json.dumps(r))
    write_report(out, figures=False, sweep_seconds=472.0, command="greedy-perspectives reproduce --out results")
    return out


def _table(block: str, title: str) -> dict[str, list[str]]:
    part = block[block.index(title):]
    part = part[part.index("| Test |"):]
    rows = {}
    for line in part.splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    return rows


def _ms(v: list[float]) -> str:
    return f"{statistics.fmean(v):.1f} ± {statistics.pstdev(v):.1f}"


def test_the_block_holds_table_ii_of_both_modes_computed_from_the_run_files(results):
    block = (results / BLOCK_FILE).read_text()
    assert block.startswith(BEGIN + "\n") and block.endswith(END + "\n")
    ac = _table(block, "**`authors-code` mode**")
    assert ac["Merge"] == [f"{FORM[('merge', 'authors-code')]:.1f} / {M.formation:.0f}",
                           f"{_ms(NOCOL_MERGE['authors-code'])} / {M.nocol_mean:.0f} ± {M.nocol_std:.0f}",
                           f"0.2 / {M.collision_rate:.1f}",
                           f"{_ms(SEQ_MERGE['authors-code'])} / {M.seq_mean:.0f} ± {M.seq_std:.0f}"]
    assert ac["Split"] == [f"{NOT_RUN} / {paper.TABLE_II['split'].formation:.0f}"] + ac["Split"][1:]
    pm = _table(block, "**`paper` mode**")
    assert pm["Corridor"] == ["1900.0", _ms(NOCOL_CORR["paper"]), "0.2", _ms(SEQ_CORR["paper"])]
    assert pm["Large"] == [NOT_RUN] * 4
    # 2 scenarios x 3 targeted cells; Corridor's two sequential means miss the paper's band
    assert "4 of 6 cells meet their targets" in block
    assert "`greedy-perspectives reproduce --out results` took **7 min 52 s** for the sweep on " in block
    assert f"{os.cpu_count()} CPUs" in block
    n = len(_runs())
    assert f"{n} runs (main 20, quirks 8)" in block and n == 28


def test_the_blocks_sentences_carry_each_deviations_range_and_the_constraints_cost(results):
    block = (results / BLOCK_FILE).read_text()
    # paper-mode Sequential means: Merge 1310, Corridor 2000; camera quirk: Merge -8.9 %, Corridor +6.0 %
    assert "their state-keyed view cache (robot 0's tilt reused) by -8.9 % to +6.0 %" in block
    assert "the `dx + dy == 0` stationary bug by -0.1 %" in block
    # record(): view_reward is 3 steps of 4 x per, so H + 1 averaging gives 3/4 of per: -25 %
    assert "H + 1 averaging alone moves their sequential numbers by -25.0 %" in block
    assert "start cells" not in block  # no such runs: no clause
    assert "Against the published Formation column: the authors-code formation within 0.5 % (most: Merge, of 2 " \
           "scenarios run)." in block
    assert "Constraints never cost more than 0.7 % of view reward." in block
    # paper mode: formation 1400 > 1310 in Merge, 1900 < 2000 in Corridor
    assert "beats the sequential planner in Merge." in block
    assert "In authors-code mode" in block and "claims judged hold" in block


def test_effect_ranges_per_scenario():
    e = effect_ranges(ReportData(_runs()))
    assert e["camera"] == pytest.approx({"merge": -0.089, "corridor": 0.06})
    # the larger cost of the two modes: Merge authors-code 1274 / 1279, Corridor paper 2000 / 2014
    assert e["constraints"] == pytest.approx({"merge": 1 - M.seq_mean / (M.nocol_mean + 4),
                                              "corridor": 1 - 2000 / 2014})
    assert e["formation_gap"] == pytest.approx({"merge": 0.005, "corridor": 0.002})
    assert e["formation_no_inside"] == {} and e["start_cells"] == {}


def test_splice_replaces_only_the_block_and_needs_one_pair_of_markers():
    text = f"intro\n{BEGIN}\nold\n{END}\ntail\n"
    assert splice(text, f"{BEGIN}\nnew\n{END}\n") == f"intro\n{BEGIN}\nnew\n{END}\ntail\n"
    for bad in ("no markers\n", f"{END}\n{BEGIN}\n", f"{BEGIN}\n{BEGIN}\n{END}\n"):
        with pytest.raises(ReadmeError, match="README.md: expected one"):
            splice(bad, "x")


def test_report_readme_check_fails_on_a_stale_block_and_write_makes_it_current(results, tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\n\n{BEGIN}\nA full run took 7 min 51 s.\n{END}\n\nThe rest.\n")
    run = CliRunner().invoke
    stale = run(cli, ["report", "readme", str(results), "--check", str(readme)])
    assert stale.exit_code == 1 and "stale" in stale.output, stale.output
    wrote = run(cli, ["report", "readme", str(results), "--write", str(readme)])
    assert wrote.exit_code == 0 and "rewritten" in wrote.output, wrote.output
    text = readme.read_text()
    assert text == "# Title\n\n" + (results / BLOCK_FILE).read_text() + "\nThe rest.\n"
    ok = run(cli, ["report", "readme", str(results), "--check", str(readme)])
    assert ok.exit_code == 0 and "up to date" in ok.output, ok.output
    # one edited number in the README's block is stale again
    readme.write_text(text.replace("7 min 52 s", "7 min 50 s"))
    assert run(cli, ["report", "readme", str(results), "--check", str(readme)]).exit_code == 1


def test_report_readme_errors_exit_2_naming_the_file(results, tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n")
    run = CliRunner().invoke
    r = run(cli, ["report", "readme", str(results), "--check", str(readme)])
    assert r.exit_code == 2 and f"{readme}: expected one '{BEGIN}'" in r.output, r.output
    r = run(cli, ["report", "readme", str(tmp_path / "empty"), "--check", str(readme)])
    assert r.exit_code == 2 and "no README block; run `greedy-perspectives reproduce" in r.output, r.output
    r = run(cli, ["report", "readme", str(results)])
    assert r.exit_code == 2 and "give one of --write README or --check README" in r.output
