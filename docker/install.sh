#!/bin/sh
# The Docker image's install steps, in one place. docker/Dockerfile runs them; so can you, on any
# Debian or Ubuntu machine (tests/test_packaging.py runs the python part in a fresh venv).
#
#   install.sh apt                          Debian packages for headless OpenGL (as root): Mesa's EGL
#                                           and its llvmpipe software rasteriser; no X server, no GPU
#   install.sh user NAME [UID]              a non-root user NAME owning /results and /cache
#   install.sh python VENV WHEEL [EXTRAS]   a virtual environment at VENV with WHEEL installed
#                                           (EXTRAS: e.g. "ray"); $PYTHON picks the interpreter;
#                                           $CA_BUNDLE, if that file exists, is pip's CA bundle
#   install.sh slim VENV                    drop what a run never reads from VENV: the packages'
#                                           test suites and pip's caches (about 40 MB)
#
# Environment the image sets for running (see docker/Dockerfile): EGL_PLATFORM=surfaceless,
# GREEDY_PERSPECTIVES_CACHE=/cache, MPLCONFIGDIR=/tmp/matplotlib.
set -eu

# libgl1: glcontext's EGL backend loads libGL.so.1 (the glvnd dispatcher) next to libEGL.so.1.
APT_PACKAGES="libegl1 libegl-mesa0 libgl1-mesa-dri libgl1"

usage() {
  sed -n '5,12p' "$0" >&2
  exit 2
}

cmd="${1:-}"
[ $# -gt 0 ] && shift
case "$cmd" in
  apt)
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q
    # shellcheck disable=SC2086
    apt-get install -y -q --no-install-recommends $APT_PACKAGES
    apt-get clean
    rm -rf /var/lib/apt/lists/*
    ;;
  user)
    [ $# -ge 1 ] || usage
    name="$1"
    uid="${2:-1000}"
    id -u "$name" >/dev/null 2>&1 || useradd --create-home --uid "$uid" --shell /bin/sh "$name"
    mkdir -p /results /cache
    chown "$name:" /results /cache
    ;;
  python)
    [ $# -ge 2 ] || usage
    venv="$1"
    wheel="$2"
    extras="${3:-}"
    [ -f "$wheel" ] || { echo "install.sh: no wheel at $wheel" >&2; exit 2; }
    "${PYTHON:-python3}" -m venv "$venv"
    if [ -n "${CA_BUNDLE:-}" ] && [ -s "$CA_BUNDLE" ]; then
      export PIP_CERT="$CA_BUNDLE"  # only for this step: the bundle stays outside the image
    fi
    if [ -n "$extras" ]; then
      "$venv/bin/python" -m pip install -q "$wheel[$extras]"
    else
      "$venv/bin/python" -m pip install -q "$wheel"
    fi
    # fail the build here, not at the first run, if the package or its data did not install
    "$venv/bin/python" -c "import greedy_perspectives.scenario as s; print('installed greedy-perspectives', \
__import__('greedy_perspectives').__version__, 'with scenarios', ', '.join(s.shipped_names()))"
    ;;
  slim)
    [ $# -ge 1 ] || usage
    site=$(find "$1/lib" -maxdepth 2 -name site-packages -type d)
    # the test suites numpy, matplotlib & co. ship (never imported by a run), and stray caches
    find "$site" -depth -type d -name tests -path '*/numpy/*' -exec rm -rf {} +
    find "$site" -depth -type d -name tests -path '*/matplotlib/*' -exec rm -rf {} +
    find "$site" -depth -type d -name tests -path '*/pandas/*' -exec rm -rf {} + 2>/dev/null || true
    rm -rf /root/.cache/pip
    ;;
  *)
    usage
    ;;
esac
