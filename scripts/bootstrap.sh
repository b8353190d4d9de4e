#!/usr/bin/env bash
# Creates .venv with Python >= 3.12 and installs the project (editable) with its test tools.
# Idempotent: re-runs pip only when pyproject.toml is newer than the last install.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}

find_python() {
  local c
  for c in "${PYTHON:-}" python3.13 python3.12; do
    [ -n "$c" ] && command -v "$c" >/dev/null 2>&1 && "$c" -c 'import sys; assert sys.version_info >= (3, 12)' 2>/dev/null \
      && { command -v "$c"; return; }
  done
  # pyenv installs interpreters that its shims hide unless selected; look in its versions folder directly.
  local root
  root=$(pyenv root 2>/dev/null || echo "${PYENV_ROOT:-$HOME/.pyenv}")
  for c in "$root"/versions/3.12*/bin/python3.12 "$root"/versions/3.13*/bin/python3.13; do
    [ -x "$c" ] && { echo "$c"; return; }
  done
  echo "error: Python >= 3.12 not found (lerobot 0.6.1 needs it); install it or set PYTHON=/path/to/python3.12" >&2
  exit 1
}

# torchcodec (LeRobot's video decoder) loads the system FFmpeg libraries; without them LeRobot falls back to
# pyav after a long warning. Install them where we can (root on Debian), otherwise carry on with pyav.
if ! ldconfig -p 2>/dev/null | grep -q libavutil && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "installing FFmpeg libraries for torchcodec"
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq ffmpeg; } >/dev/null 2>&1 \
    || echo "warning: could not install ffmpeg; video decoding falls back to pyav" >&2
fi

if [ ! -x "$VENV/bin/python" ]; then
  py=$(find_python)
  echo "creating $VENV with $py"
  "$py" -m venv "$VENV"
  "$VENV/bin/pip" install -q --upgrade pip
fi
stamp="$VENV/.rtot-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  "$VENV/bin/pip" install -q -e '.[dev]'
  touch "$stamp"
fi
