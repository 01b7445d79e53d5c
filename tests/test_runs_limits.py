"""runs/limits.py and ``study limits``: the equal-limits runs end to end on Split, start 0."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from greedy_perspectives.cli import cli


@pytest.mark.slow
def test_study_limits_runs_the_five_columns_and_writes_the_section(tmp_path):
    out = tmp_path / "res"
    r = CliRunner().invoke(cli, ["--cache-dir", str(tmp_path / "cache"), "study", "limits", "--only", "split",
                                 "--starts", "0", "--out", str(out), "--workers", "1"])
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines()[-1] == f"limits: {out / 'LIMITS.md'}"
    runs = {p.stem: json.loads(p.read_text()) for p in (out / "runs").glob("*.json")}
    assert set(runs) == {"split-sequential-0", "split-formation", "split-formation-tracking-0",
                         "split-sequential-0-motion-fast", "split-formation-tracking-0-motion-fast"}
    fast, slow = runs["split-sequential-0-motion-fast"], runs["split-sequential-0"]
    assert fast["motion"] == "fast" and fast["group"] == "limits-fast" and slow["group"] == "main"
    assert sum(fast["states_explored"]) > sum(slow["states_explored"])
    for stem in ("split-formation-tracking-0", "split-sequential-0-motion-fast",
                 "split-formation-tracking-0-motion-fast"):
        rec = runs[stem]
        assert (rec["env_collisions"], rec["inter_robot_collisions"]) == (0, 0), stem
    # the fast plan uses its speed (a step of two cells) and the paper-motion plans never do
    def longest(rec):
        return max(int(np.abs(np.diff(np.asarray(t["states"])[:, :2], axis=0)).max()) for t in rec["trajectories"])
    assert longest(fast) == 2 and longest(slow) == 1 and longest(runs["split-formation-tracking-0"]) == 1
    text = (out / "LIMITS.md").read_text()
    assert text.startswith("## Who wins under equal limits")
    assert f"{slow['per_robot_view_reward']:.1f} (n=1)" in text and f"{fast['per_robot_view_reward']:.1f} (n=1)" in text
    assert "- **Split:** " in text and "- **Large:** not run." in text


def test_study_limits_refuses_an_unknown_scenario(tmp_path):
    r = CliRunner().invoke(cli, ["study", "limits", "--only", "spilt", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "spilt" in r.output and "Traceback" not in r.output
