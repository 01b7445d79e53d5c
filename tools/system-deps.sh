#!/bin/sh
# The one list of Debian/Ubuntu packages this project needs, used by README.md's set-up line and by
# .ci/run, so the two cannot drift. Installs only what is missing; works as root (a container) and
# as a user with sudo. Usage: sh tools/system-deps.sh
#   libegl1 libegl-mesa0 libgl1-mesa-dri  Mesa's EGL and its llvmpipe software rasteriser (headless GL)
#   libgl1        the GL dispatcher: glcontext's EGL backend loads libGL.so.1 too
#   libosmesa6    the optional OSMesa fallback (its tests skip, saying so, where it is absent;
#                 Debian 13 / Mesa >= 25.1 no longer ship it, so it is installed only where it exists)
#   python3-venv make  make install creates .venv
set -eu
REQUIRED="libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 python3-venv make"
OPTIONAL="libosmesa6"

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "error: not root and no sudo: run as root: apt-get install $REQUIRED" >&2; exit 2; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
missing=""
for p in $REQUIRED $OPTIONAL; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
[ -n "$missing" ] || { echo "system packages: all present"; exit 0; }
$SUDO apt-get update -q
install=""
for p in $missing; do
  case " $OPTIONAL " in
    *" $p "*) apt-cache show "$p" >/dev/null 2>&1 || { echo "note: optional $p is not in this release; skipped"; continue; } ;;
  esac
  install="$install $p"
done
# shellcheck disable=SC2086
$SUDO apt-get install -y -q --no-install-recommends $install
