# corridor: converted by tools/convert_reference.py from the authors' experiment files
# (seq.yaml, form.yaml, rr.yaml, map.npy, starts.csv). Format: docs/scenarios.md.
name: corridor
description: "Robots move through a narrow corridor: the collision-aware part of the planner."

world:
  height_map: map.npy        # 30 x 30 float64 metres, cell (i, j) spans [i, i+1) x [j, j+1)
  grid_size: 1                 # m
  flight_altitude: 5         # m, every robot (REFERENCE.md); cells >= 5 m block
  time_step: 0.3             # s
  horizon: 17                # time steps

# The authors' files give max_translation_velocity 0.8 m/s and max_rotation_speed 0.1 rad/s,
# which at 0.3 s per step would allow 0.24 m and 0.03 rad: no motion at all. Their planner
# ignores them and moves to the 8 neighbouring cells (or stays) and turns by -1, 0, +1 of 8
# headings per step; these per-step bounds say exactly that.
motion:
  headings: 8
  max_translation: 1.5       # m per step: the 8 neighbours (diagonal 1.414 m), not 2 cells
  max_heading_change: 0.7854 # rad per step: one heading step of 2 pi / 8

# Cameras: intrinsics focal, width, height (px) as shipped; tilt in rad from straight down,
# per robot as shipped (the paper's text says 1.4, 10 deg below the horizon, for all);
# render_scale 0.1 as in the authors' code (400 x 300 px, counts x 100).
robots:
  - name: robot0
    camera: &tilt1_4 {focal: 2500, width: 4000, height: 3000, tilt: 1.4, render_scale: 0.1}
  - name: robot1
    camera: &tilt1_2 {focal: 2500, width: 4000, height: 3000, tilt: 1.2, render_scale: 0.1}

# Actors: the authors' code draws 1 x 1 x 2.5 m boxes whatever the files' geometry says.
actors:
  - name: actor0
    shape: {type: box, width: 1, length: 1, height: 2.5}
    trajectory:    # [x, y, theta] per time step
      - [12, 8, 0]
      - [13, 9, 0]
      - [14, 9, 0]
      - [15, 10, 0]
      - [15.5, 11, 0]
      - [14.5, 12, 0]
      - [15, 13, 0]
      - [15, 14, 0]
      - [15, 15, 0.1]
      - [15, 16, 0.2]
      - [15, 17, 0.3]
      - [15, 18, 0.3]
      - [15, 19, 0.5]
      - [15.5, 20, 0.7]
      - [16, 21, 0.7]
      - [17, 22, 0.7]
      - [18, 22, 0.7]
  - name: actor1
    shape: {type: box, width: 1, length: 1, height: 2.5}
    trajectory:    # [x, y, theta] per time step
      - [17, 9, 0.1]
      - [16, 9.5, 0.2]
      - [15.5, 10, 0.3]
      - [15, 12, 0.4]
      - [16, 13, 0.5]
      - [15, 14, 0.6]
      - [15, 15, 0.8]
      - [15, 16, 0.8]
      - [15.5, 17, 0.9]
      - [15, 18, 1.2]
      - [15, 19.5, 1.4]
      - [15, 20.5, 1.5]
      - [15, 21, 1.8]
      - [14, 22, 1.8]
      - [14, 21, 1.8]
      - [13, 21, 1.8]
      - [12, 22, 1.8]

planner:
  stationary_reward: 100          # epsilon of eq. stationary (the authors' +100)
  inter_robot_constraints: true
  round_robin_iterations: 5       # rr.yaml

formation:                        # form.yaml
  robots_per_actor: 1
  radius: 5                       # m
  height: 5                       # m
  orientations: 8
  camera: {focal: 2500, width: 4000, height: 3000, tilt: 1.4, render_scale: 0.1}

# 10 start configurations, rows x,y,z,theta; configuration k is rows k*N .. k*N+N-1.
starts: starts.csv
