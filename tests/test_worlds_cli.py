"""``scenario new`` / ``scenario generate`` from the command line: bad input and end to end.

Issue "Your own world". Every bad input gives exactly one line ``error: FILE: what``, exit code 2,
no traceback, and leaves nothing behind (no OUT_DIR, no temporary folder). The table below is the
issue's list; each row builds its broken input in a fresh folder (the test's working directory,
so messages show short relative paths).
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from greedy_perspectives.cli import cli
from greedy_perspectives.scenario import load

ROS_YAML = ("image: {image}\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
            "free_thresh: 0.196\n")


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def ros_map(free: np.ndarray, res: float = 0.5, name: str = "site") -> str:
    """Write ``name.pgm`` + ``name.yaml``; ``free (H, W) bool`` (row 0 = top). Returns the YAML name."""
    Image.fromarray(np.where(free, 254, 0).astype(np.uint8), mode="L").save(f"{name}.pgm")
    with open(f"{name}.yaml", "w") as fh:
        fh.write(ROS_YAML.format(image=f"{name}.pgm", res=res))
    return f"{name}.yaml"


def tracks(text: str = "id,t,x,y\n1,0,1,1\n1,3,4,1\n2,0,1,3\n2,3,4,4\n", name: str = "walk.csv") -> str:
    with open(name, "w") as fh:
        fh.write(text)
    return name


def open_map() -> str:
    return ros_map(np.ones((12, 12), dtype=bool))


# Each case: (id, setup() -> extra CLI args, the exact error line).
def _missing_image():
    with open("site.yaml", "w") as fh:
        fh.write(ROS_YAML.format(image="gone.pgm", res=0.5))
    return ["--occupancy", "site.yaml", "--tracks", tracks()]


def _bad_resolution():
    ros_map(np.ones((4, 4), dtype=bool))
    with open("site.yaml", "w") as fh:
        fh.write(ROS_YAML.format(image="site.pgm", res=-0.05))
    return ["--occupancy", "site.yaml", "--tracks", tracks()]


def _rgb_heightmap():
    Image.fromarray(np.zeros((8, 8, 3), dtype=np.uint8), mode="RGB").save("height.png")
    return ["--heightmap", "height.png", "--max-height", "10", "--tracks", tracks()]


def _mesh_without_faces():
    with open("points.obj", "w") as fh:
        fh.write("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    return ["--mesh", "points.obj", "--tracks", tracks()]


def _flat_mesh():
    with open("wall.obj", "w") as fh:  # a triangle standing in the x-z plane: no extent along y
        fh.write("v 0 0 0\nv 4 0 0\nv 0 0 3\nf 1 2 3\n")
    return ["--mesh", "wall.obj", "--tracks", tracks()]


def _tracks_without_x():
    return ["--occupancy", open_map(), "--tracks", tracks("id,t,px,py\n1,0,1,1\n1,1,2,1\n")]


def _single_sample():
    return ["--occupancy", open_map(), "--tracks", tracks("id,t,x,y\n1,0,1,1\n1,1,2,1\n7,0.5,3,3\n")]


def _crowd_too_big():
    free = np.zeros((12, 12), dtype=bool)
    free[5, 4:7] = True  # three free pixels = three 0.5 m cells... max-pooled onto 1 m cells: none walkable
    free[6:10, 2:6] = True  # a 2 x 2 m room: 4 walkable 1 m cells
    return ["--occupancy", ros_map(free), "--crowd", "5"]


def _too_many_robots():
    free = np.zeros((12, 12), dtype=bool)
    free[2:6, 2:6] = True  # 2 x 2 m: 4 free 1 m cells
    return ["--occupancy", ros_map(free), "--tracks", tracks(), "--robots", "5"]


BAD_INPUT = [
    ("missing image next to the map YAML", _missing_image, "error: site.yaml: image: file not found: gone.pgm"),
    ("bad resolution", _bad_resolution, "error: site.yaml: resolution: expected a number > 0, got -0.05"),
    ("image that is not grayscale", _rgb_heightmap,
     "error: height.png: not a grayscale image (mode RGB, 3 channels); save it with one channel (mode L)"),
    ("mesh with no faces", _mesh_without_faces, "error: points.obj: the mesh has no faces"),
    ("mesh with no extent", _flat_mesh,
     "error: wall.obj: the mesh has no extent in x and y (size 4 x 0 m with --up z)"),
    ("tracks CSV without x", _tracks_without_x,
     "error: walk.csv: no 'x' column (columns: id, t, px, py); name one with --columns x=NAME"),
    ("actor with fewer than two samples", _single_sample,
     "error: walk.csv: actor '7': 1 sample (at least 2 are needed to interpolate)"),
    ("crowd that cannot be placed", _crowd_too_big,
     "error: site.yaml: a crowd of 5 cannot be placed: the largest walkable area has 4 cells "
     "(one per actor needed; walkable: height <= 0.3 m)"),
    ("--robots larger than the free cells", _too_many_robots,
     "error: site.yaml: --robots 5 is more than the 4 free cells of the map (height < flight altitude 5 m)"),
]


@pytest.mark.parametrize("setup, expected", [c[1:] for c in BAD_INPUT], ids=[c[0] for c in BAD_INPUT])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, monkeypatch, setup, expected):
    monkeypatch.chdir(tmp_path)
    args = setup()
    before = sorted(p.name for p in tmp_path.iterdir())
    res = run("scenario", "new", "out", *args)
    assert res.exit_code == 2, res.output
    assert res.output.strip().splitlines() == [expected]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no out/, no .out.*.part


def test_usage_errors_exit_2(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = run("scenario", "new", "out", "--tracks", tracks())
    assert res.exit_code == 2 and "give exactly one of --heightmap, --occupancy, --mesh (got 0)" in res.output
    res = run("scenario", "new", "out", "--occupancy", open_map())
    assert res.exit_code == 2 and "give exactly one of --tracks FILE or --crowd N" in res.output
    res = run("scenario", "new", "out", "--occupancy", open_map(), "--tracks", tracks(), "--columns", "x")
    assert res.exit_code == 2 and "expected ROLE=COLUMN" in res.output
    assert not (tmp_path / "out").exists()


def test_existing_out_dir_is_kept_unless_force(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "mine.txt").write_text("keep")
    args = ["scenario", "new", "out", "--occupancy", open_map(), "--tracks", tracks()]
    res = run(*args)
    assert res.exit_code == 2
    assert res.output.strip() == "error: out: already exists (choose another folder or pass --force to replace it)"
    assert (tmp_path / "out" / "mine.txt").read_text() == "keep"
    res = run(*args, "--force")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["map.npy", "scenario.yaml", "starts.csv"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_worked_example_of_docs_occupancy_map_and_tracks(tmp_path, request):
    ex = request.config.rootpath / "examples" / "worlds"
    out = tmp_path / "yard"
    args = ["scenario", "new", str(out), "--occupancy", str(ex / "yard.yaml"), "--tracks", str(ex / "walkers.csv"),
            "--columns", "id=pedestrian,x=pos_x,y=pos_y", "--fps", "10", "--horizon", "20", "--robots", "3",
            "--seed", "1"]
    res = run(*args)
    assert res.exit_code == 0, res.output
    assert res.output == (f"wrote {out}/scenario.yaml: 24 x 20 cells, 126 blocked, 3 actors, 20 steps, "
                          "3 robots, 10 start configurations\n")
    sc = load(out)
    # 84 fence cells, a 5 x 5 building, a 10-cell thin wall (0.3 m, max-pooled to whole cells),
    # a 0.8 m post over 2 x 2 cells, 3 cells of the unknown corner not already fence
    assert int(sc.world.blocked.sum()) == 126 and sc.world.height_map.max() == 7.0
    assert [a.name for a in sc.actors] == ["1", "2", "3"]
    # pedestrian 1 starts at frame 0 at map (0, 2.006): scenario (2, 3.006) (origin (-2, -1))
    assert np.allclose(sc.actors[0].trajectory[0, :2], [2.0, 3.006])
    # pedestrians 2 and 3 start at frame 5: held at their first sample until t = 0.5 s
    assert np.allclose(sc.actors[1].trajectory[0, :2], sc.actors[1].trajectory[1, :2])
    again = tmp_path / "again"
    assert run(*[str(again) if a == str(out) else a for a in args]).exit_code == 0
    for name in ("map.npy", "starts.csv"):
        assert (out / name).read_bytes() == (again / name).read_bytes()
    free = run(*[str(tmp_path / "free") if a == str(out) else a for a in args], "--unknown", "free")
    assert "123 blocked" in free.output


def test_generate_writes_a_valid_world_deterministically(tmp_path):
    outs = []
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        res = run("scenario", "generate", str(tmp_path / name), "--kind", "city", "--size", "24x20", "--actors", "3",
                  "--seed", str(seed))
        assert res.exit_code == 0, res.output
        assert res.output.startswith(f"wrote {tmp_path / name}/scenario.yaml: 24 x 20 cells, ")
        assert res.output.endswith(", 3 actors, 15 steps, 2 robots, 10 start configurations\n")
        outs.append({p.name: p.read_bytes() for p in (tmp_path / name).iterdir()})
    a, b, c = outs
    assert a["map.npy"] == b["map.npy"] and a["starts.csv"] == b["starts.csv"]
    assert a["scenario.yaml"].split(b"\n")[3:] == b["scenario.yaml"].split(b"\n")[3:]  # all but the name lines
    assert a["map.npy"] != c["map.npy"]
    res = run("scenario", "generate", str(tmp_path / "d"), "--kind", "city", "--size", "40")
    assert res.exit_code == 2 and "expected NXxNY cells such as 40x40" in res.output


def test_docs_error_table_shows_the_tested_lines(request):
    doc = (request.config.rootpath / "docs" / "worlds.md").read_text()
    for name, _, expected in BAD_INPUT:
        assert f"`{expected}`" in doc, f"docs/worlds.md lacks the line for {name}: {expected}"


def test_reproduce_runs_the_experiment_set_on_user_scenarios(tmp_path):
    for name, kind in (("w1", "forest"), ("w2", "corridor")):
        res = run("scenario", "generate", str(tmp_path / name), "--kind", kind, "--size", "10x10", "--actors", "1",
                  "--horizon", "3", "--seed", "2")
        assert res.exit_code == 0, res.output
    out = tmp_path / "rep"
    res = run("--cache-dir", str(tmp_path / "cache"), "reproduce", "--scenario", str(tmp_path / "w1"), "--scenario",
              str(tmp_path / "w2"), "--starts", "0-1", "--out", str(out), "--workers", "1")
    assert res.exit_code == 0, res.output
    # per scenario: sequential and nocol on 2 starts, 1 formation, and scaling on 2 starts (one run
    # each plans both robots and also writes the 1-robot run taken from it)
    assert "14 runs done, 0 already done (skipped), 0 failed" in res.output
    assert len(list((out / "runs").glob("*.json"))) == 18
    text = (out / "REPORT.md").read_text()
    for name in ("w1", "w2"):
        section = text[text.index(f"## {name}"):]
        assert "| Sequential | 2 |" in section and "| Seq. w/o inter-robot | 2 |" in section
        assert "| Formation | 1 |" in section
        assert "| 1 | 2 |" in section and "| 2 | 2 |" in section
        assert (out / "figures" / f"{name}_plans.png").stat().st_size > 0
        assert (out / "figures" / f"{name}_scaling.png").stat().st_size > 0
        assert (out / "tables" / f"{name}_results.md").read_text().startswith("| planner |")
    assert "published" not in text.lower()
