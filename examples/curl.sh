#!/usr/bin/env bash
# The reward-oracle service from the shell: every endpoint once (docs/service.md).
# Usage: examples/curl.sh [URL] [SCENARIO]     (start it first: greedy-perspectives serve split)
set -euo pipefail
URL=${1:-http://127.0.0.1:8765}
SC=${2:-split}
J=(-H 'Content-Type: application/json')

echo "# health and readiness"
curl -fsS "$URL/health"; echo

echo "# the loaded scenarios, and one described (grid, blocked cells, faces, robots, cameras, ...)"
curl -fsS "$URL/scenarios"; echo
DESC=$(curl -fsS "$URL/scenarios/$SC")
echo "${DESC:0:400} ..."

echo "# densities (px/m^2 per face): robot 0 from discrete states [x, y, heading, t]"
curl -fsS "${J[@]}" -d '{"views": [{"robot": 0, "states": [[15, 1, 0, 0], [15, 1, 0, 1]]}]}' \
  "$URL/scenarios/$SC/densities"; echo

echo "# ... robot 1's camera from continuous poses [x, y, z, yaw, t], answered as base64 float32"
curl -fsS "${J[@]}" -d '{"views": [{"camera": 1, "poses": [[15.5, 1.5, 5.0, 0.0, 0]]}], "format": "base64"}' \
  "$URL/scenarios/$SC/densities"; echo

echo "# ... an inline camera, and query objects (one per view, discrete or continuous)"
curl -fsS "${J[@]}" -d '{
  "views": [{"camera": {"focal": 2500, "width": 4000, "height": 3000, "tilt": 1.3}, "poses": [[15.5, 1.0, 6.0, 0.0, 2]]}],
  "queries": [{"robot": 0, "x": 15, "y": 1, "heading": 0, "t": 0},
              {"robot": 2, "x": 19.5, "y": 3.5, "z": 5, "yaw": 1.5, "t": 0}]}' \
  "$URL/scenarios/$SC/densities"; echo

echo "# view reward of two robots over two steps, and their marginal gain on top of a prior"
curl -fsS "${J[@]}" -d '{"views": [{"robot": 0, "states": [[15, 1, 0, 0], [15, 1, 0, 1]]},
                                   {"robot": 1, "states": [[12, 3, 7, 0], [12, 3, 7, 1]]}]}' \
  "$URL/scenarios/$SC/view-reward"; echo

echo "# a first-person PNG of robot 0 at step 3"
OUT="${TMPDIR:-/tmp}/greedy-perspectives-view.png"
curl -fsS "${J[@]}" -d '{"robot": 0, "state": [15, 1, 0], "t": 3, "scale": 1.0}' \
  "$URL/scenarios/$SC/image" -o "$OUT"
echo "wrote $OUT ($(wc -c < "$OUT") bytes)"

echo "# an error: 4xx with the field at fault"
curl -sS "${J[@]}" -w '  (HTTP %{http_code})\n' -d '{"views": [{"robot": 0, "states": [[15, 1, 0, 99]]}]}' \
  "$URL/scenarios/$SC/densities"
