"""``bench executors`` (bench/executors.py): its record from a real small sweep, the table it writes
into docs/scaling.md, and the markers it needs. No timing is asserted (figures come from the command)."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from greedy_perspectives.bench.executors import BEGIN, END, bench_executors, executors_table, splice
from greedy_perspectives.cli import cli as main
from greedy_perspectives.runs.inputs import InputError


def _record() -> dict:
    cfg = {"local-1": ([8.3, 9.0, 7.1], [21.8], [337692], [8.1]),
           "local-2": ([6.7, 6.3, 10.4], [31.5], [569519], [5.0])}
    return {"configs": {k: {"executor": "local", "workers": int(k[-1]), "cold_seconds": c, "work_seconds": w,
                            "rendered": n, "warm_seconds": h} for k, (c, w, n, h) in cfg.items()},
            "speedup": {"local": 1.24}, "same_results": True, "runs": 80, "rounds": 3,
            "scenarios": ["split", "merge"], "planners": ["sequential", "nocol"],
            "machine": {"machine": "x86_64 box", "cpus": 2, "python": "3.11.7", "greedy_perspectives": "0.1.0"}}


def test_the_table_shows_every_round_the_medians_ratio_work_and_views_rendered():
    text = executors_table(_record())
    assert text.startswith("`greedy-perspectives bench executors --rounds 3`: `sweep split merge --planner "
                           "sequential --planner nocol --start all` (80 runs)")
    assert "machine: x86_64 box, 2 CPUs, Python 3.11.7" in text and text.splitlines()[0].endswith("timing): yes.")
    assert text.splitlines()[-1] == ("| local | 8.3, 9.0, 7.1 s (median 8.3) | 6.7, 6.3, 10.4 s (median 6.7) | 1.24x | "
                                     "21.8 / 31.5 s | 337,692 / 569,519 | 8.1 s / 5.0 s |")
    assert "**no**." in executors_table(dict(_record(), same_results=False))


def test_splice_replaces_only_what_lies_between_the_markers():
    doc = f"intro\n{BEGIN}\nold table\n{END}\noutro\n"
    assert splice(doc, "| new |") == f"intro\n{BEGIN}\n| new |\n{END}\noutro\n"
    for bad in ("no markers", f"{END}\n{BEGIN}"):
        with pytest.raises(InputError, match="markers") as err:
            splice(bad, "x", "docs/x.md")
        assert err.value.param == "doc" and "docs/x.md" in str(err.value)


def test_the_doc_carries_the_markers_so_the_command_can_write_its_table():
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "scaling.md").read_text()
    assert doc.index(BEGIN) < doc.index(END)
    assert "| local |" in doc[doc.index(BEGIN):doc.index(END)]  # the table the command wrote is there


def test_a_doc_without_markers_is_refused_before_any_sweep(tmp_path):
    doc = tmp_path / "plain.md"
    doc.write_text("no markers here\n")
    res = CliRunner().invoke(main, ["bench", "executors", "--doc", str(doc), "--executor", "local"])
    assert res.exit_code == 2 and "markers" in res.output and "Traceback" not in res.output
    assert doc.read_text() == "no markers here\n"


@pytest.mark.gl
@pytest.mark.slow
def test_a_small_real_sweep_gives_one_record_per_configuration_with_the_same_results():
    r = bench_executors(("split",), ("sequential",), starts=[0, 1], rounds=1, executors=("local",))
    assert set(r["configs"]) == {"local-1", "local-2"} and r["runs"] == 2 and r["same_results"] is True
    for c in r["configs"].values():
        assert len(c["cold_seconds"]) == len(c["warm_seconds"]) == len(c["rendered"]) == 1
        assert c["rendered"][0] > 0 and c["work_seconds"][0] > 0
    assert r["speedup"]["local"] == round(r["configs"]["local-1"]["cold_seconds"][0]
                                          / r["configs"]["local-2"]["cold_seconds"][0], 2)
