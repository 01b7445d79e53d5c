#!/bin/sh
# `make docker-smoke`: build the image from the staged context (dist/docker) and check it end to
# end: `doctor`, then the demo (`reproduce --only split --starts 0 --no-scaling --no-limits --no-exact --no-receding`) writing to the
# /results volume, read back here from a host folder. docs/docker.md explains each choice.
#
#   docker/smoke.sh CONTEXT IMAGE OUT [EXTRAS]
#
# Engine: $ENGINE, `docker` or `podman` (default: podman if installed, else docker). With podman,
# storage is $STORAGE_DRIVER (default vfs: works inside containers and unprivileged), the build
# uses `--isolation chroot` and the checks run with `buildah run --isolation chroot` (where
# `podman run` cannot set its rlimits). $BASE names another base image (e.g. a local stand-in for
# python:3.11-slim-bookworm). $CA_BUNDLE (default: /etc/ssl/certs/ca-certificates.crt if present)
# goes to pip as a build secret, never into a layer.
set -eu
ctx="$1"; image="$2"; out="$3"; extras="${4:-service}"
engine="${ENGINE:-$(command -v podman >/dev/null 2>&1 && echo podman || echo docker)}"
driver="${STORAGE_DRIVER:-vfs}"
ca="${CA_BUNDLE:-/etc/ssl/certs/ca-certificates.crt}"
secret=""
[ -s "$ca" ] && secret="--secret id=ca,src=$ca"
from=""
[ -n "${BASE:-}" ] && from="--from $BASE"
mkdir -p "$out"
out=$(cd "$out" && pwd)
t0=$(date +%s)
if [ "$engine" = podman ]; then
  # shellcheck disable=SC2086
  podman --storage-driver "$driver" build --isolation chroot $from $secret --build-arg EXTRAS="$extras" \
      -t "$image" "$ctx"
else
  # shellcheck disable=SC2086
  DOCKER_BUILDKIT=1 docker build $secret --build-arg EXTRAS="$extras" -t "$image" "$ctx"
fi
t1=$(date +%s)
if [ "$engine" = podman ]; then
  size=$(podman --storage-driver "$driver" image inspect "$image" --format '{{.Size}}')
else
  size=$(docker image inspect "$image" --format '{{.Size}}')
fi
echo "smoke: built $image in $((t1 - t0)) s, $((size / 1000000)) MB"

run() {  # run the image's command with ARGS, /results = $out, as the calling user
  if [ "$engine" = podman ]; then
    ctr=$(buildah --storage-driver "$driver" from "$image")
    rc=0
    buildah --storage-driver "$driver" run --isolation chroot --user "$(id -u):$(id -g)" \
        -v "$out:/results:rw" "$ctr" -- greedy-perspectives "$@" || rc=$?
    buildah --storage-driver "$driver" rm "$ctr" >/dev/null
    return $rc
  fi
  docker run --rm --user "$(id -u):$(id -g)" -v "$out:/results" "$image" "$@"
}

run doctor --seconds 0.5
t2=$(date +%s)
run reproduce --only split --starts 0 --no-scaling --no-limits --no-exact --no-receding --out /results/demo
t3=$(date +%s)
test -s "$out/demo/REPORT.md" && test -s "$out/demo/summary.csv" && test -s "$out/demo/figures/scenarios.png"
runs=$(ls "$out/demo/runs"/*.json | wc -l)
echo "smoke: doctor ok; demo $((t3 - t2)) s, $runs run files and REPORT.md read back from $out/demo"
