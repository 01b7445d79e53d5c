#!/usr/bin/env bash
# Install what the viewer's browser tests need on Debian: the system Chromium and its WebDriver
# (tests/test_viewer_browser.py drives them with selenium from PyPI; no browser is downloaded).
# Safe to run twice; does nothing where both are installed. Used by .ci/run.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
missing=""
for p in chromium chromium-driver; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends $missing
fi
chromium --version
chromedriver --version
