"""Convert the authors' experiment files (../shared/reference/<name>/) into scenarios/<name>/.

Run once from the repository root: ``python tools/convert_reference.py ../shared/reference``.
What is taken from where is written into each generated file's header comment.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import yaml

DESCRIPTIONS = {
    "split": "Two actors split around an obstacle and merge again (paper Fig. traj).",
    "merge": "Actors move around a corner in opposite directions and are handed off at the corner.",
    "corridor": "Robots move through a narrow corridor: the collision-aware part of the planner.",
    "forest": "Dense occlusions and collisions; two robots for three actors.",
    "large": "Eighteen robots, six actors, short walls that occlude but never block the flight altitude.",
}


def fmt(v: float) -> str:
    return repr(float(v)) if not float(v).is_integer() else str(int(v)) if abs(v) < 1e15 else repr(v)


def convert(src: Path, dst: Path) -> None:
    seq = yaml.safe_load((src / "seq.yaml").read_text())["planner"]
    form = yaml.safe_load((src / "form.yaml").read_text())["planner"]
    rr = yaml.safe_load((src / "rr.yaml").read_text())["planner"]
    w = seq["world"]
    f = form["world"]["formation"]
    name = src.name
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src / "map.npy", dst / "map.npy")
    shutil.copyfile(src / "starts.csv", dst / "starts.csv")
    agents = [a["agent"] for a in w["agents"]]
    tilts = [float(a["camera"]["tilt"]) for a in agents]
    intr = agents[0]["camera"]["intrinsics"]
    assert all(a["camera"]["intrinsics"] == intr for a in agents)
    lines = [
        f"# {name}: converted by tools/convert_reference.py from the authors' experiment files",
        "# (seq.yaml, form.yaml, rr.yaml, map.npy, starts.csv). Format: docs/scenarios.md.",
        f"name: {name}",
        f"description: \"{DESCRIPTIONS[name]}\"",
        "",
        "world:",
        "  height_map: map.npy        # 30 x 30 float64 metres, cell (i, j) spans [i, i+1) x [j, j+1)",
        f"  grid_size: {fmt(w['map']['gridSize'])}                 # m",
        "  flight_altitude: 5         # m, every robot (REFERENCE.md); cells >= 5 m block",
        f"  time_step: {w['time']['stepSize']}             # s",
        f"  horizon: {w['time']['horizon']}                # time steps",
        "",
        "# The authors' files give max_translation_velocity 0.8 m/s and max_rotation_speed 0.1 rad/s,",
        "# which at 0.3 s per step would allow 0.24 m and 0.03 rad: no motion at all. Their planner",
        "# ignores them and moves to the 8 neighbouring cells (or stays) and turns by -1, 0, +1 of 8",
        "# headings per step; these per-step bounds say exactly that.",
        "motion:",
        f"  headings: {w['state_resolution']['heading']}",
        "  max_translation: 1.5       # m per step: the 8 neighbours (diagonal 1.414 m), not 2 cells",
        "  max_heading_change: 0.7854 # rad per step: one heading step of 2 pi / 8",
        "",
    ]
    # one YAML anchor per distinct camera, referenced by the later robots that share it
    anchors = {t: "tilt" + fmt(t).replace(".", "_") for t in sorted(set(tilts))}
    lines += [
        "# Cameras: intrinsics focal, width, height (px) as shipped; tilt in rad from straight down,",
        "# per robot as shipped (the paper's text says 1.4, 10 deg below the horizon, for all);",
        "# render_scale 0.1 as in the authors' code (400 x 300 px, counts x 100).",
        "robots:",
    ]
    used = set()
    for i, t in enumerate(tilts):
        a = anchors[t]
        if t in used:
            lines.append(f"  - {{name: robot{i}, camera: *{a}}}")
        else:
            used.add(t)
            lines.append(f"  - name: robot{i}")
            lines.append(f"    camera: &{a} {{focal: {intr[0]}, width: {intr[1]}, height: {intr[2]}, "
                         f"tilt: {fmt(t)}, render_scale: 0.1}}")
    lines += [
        "",
        "# Actors: the authors' code draws 1 x 1 x 2.5 m boxes whatever the files' geometry says.",
        "actors:",
    ]
    for i, a in enumerate(w["actors"]):
        a = a["actor"]
        lines.append(f"  - name: actor{i}")
        lines.append("    shape: {type: box, width: 1, length: 1, height: 2.5}")
        lines.append("    trajectory:    # [x, y, theta] per time step")
        for p in a["trajectory"]:
            lines.append(f"      - [{', '.join(fmt(v) for v in p)}]")
    fc = f["camera"]["intrinsics"]
    lines += [
        "",
        "planner:",
        "  stationary_reward: 100          # epsilon of eq. stationary (the authors' +100)",
        f"  inter_robot_constraints: {str(seq['inter_robot_collision_constraints']).lower()}",
        f"  round_robin_iterations: {rr['iterations']}       # rr.yaml",
        "",
        "formation:                        # form.yaml",
        f"  robots_per_actor: {f['agents_per_actor']}",
        f"  radius: {fmt(f['radius'])}                       # m",
        f"  height: {fmt(f['height'])}                       # m",
        f"  orientations: {form['orientation_resolution']}",
        f"  camera: {{focal: {fc[0]}, width: {fc[1]}, height: {fc[2]}, tilt: {fmt(f['camera']['tilt'])}, render_scale: 0.1}}",
        "",
        "# 10 start configurations, rows x,y,z,theta; configuration k is rows k*N .. k*N+N-1.",
        "starts: starts.csv",
        "",
    ]
    (dst / "scenario.yaml").write_text("\n".join(lines))


if __name__ == "__main__":
    ref = Path(sys.argv[1] if len(sys.argv) > 1 else "../shared/reference")
    for name in ["split", "merge", "corridor", "forest", "large"]:
        convert(ref / name, Path("scenarios") / name)
        print("wrote", Path("scenarios") / name)
