"""Shared fixtures: real scenario files copied into temporary folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
PAPER_SCENARIOS = ["split", "merge", "corridor", "forest", "large"]


@pytest.fixture
def scenario_copy(tmp_path):
    """Copy a shipped scenario folder into tmp_path; returns (folder, parsed yaml, write)."""

    def make(name: str = "split"):
        dst = tmp_path / name
        shutil.copytree(SCENARIOS / name, dst)
        path = dst / "scenario.yaml"
        data = yaml.safe_load(path.read_text())

        def write(d=None) -> Path:
            path.write_text(yaml.safe_dump(data if d is None else d, sort_keys=False))
            return path

        return dst, data, write

    return make
