#!/usr/bin/env bash
# Install everything the tests need, then run the whole test suite.
#
#   bash scripts/test.sh            # the README's test command (CI runs exactly this)
#   bash scripts/test.sh -m "not slow and not browser"   # extra arguments go to pytest
#
# Debian packages: SuiteSparse (CHOLMOD, for the fast sparse back end) with OpenBLAS,
# Chromium for the browser tests (Playwright drives the system browser; it cannot
# download its own here) and ffmpeg for mp4 animations.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(libsuitesparse-dev libopenblas0-pthread chromium ffmpeg)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "scripts/test.sh: needs root to install ${missing[*]} (or install them first)" >&2
    exit 2
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

python3 -m pip install -q --disable-pip-version-check -e ".[all,fast,test]"
# pytest exits 5 when it collects no test: with `set -e` that fails the run, as it must;
# everything optional is installed above, so a skipped test fails the run too (tests/conftest.py)
FUNICULAR_NO_SKIPS=1 python3 -m pytest -ra "$@"
