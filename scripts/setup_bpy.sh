#!/usr/bin/env bash
# Virtual environments with the official Blender builds from PyPI ("Blender as a Python module",
# the `bpy` wheel: Blender's own build with its bundled libraries and numpy), for the tests in
# tests/bpy. Kept in ~/.cache/meshcolors (outside the repository) and made once per machine;
# pip's cache is kept too, so the ~400 MB wheel is downloaded once per machine.
#
#   bash scripts/setup_bpy.sh 4.5     prints the venv's python for bpy 4.5 LTS (cp311)
#   bash scripts/setup_bpy.sh 5.2     the same for bpy 5.2 LTS (cp313): on the host where its
#                                     /usr/bin/python3 is 3.13 (Debian 13), else inside the Debian 13 root
#                                     of scripts/trixie_root.sh: then it prints trixie:PATH, a path
#                                     inside that root (run it with trixie_root.sh run)
# Exits 3 with a one-line reason on stdout when that Blender cannot be had here.
set -euo pipefail
cd "$(dirname "$0")/.."
WHICH=${1:-4.5}
CACHE=${MESHCOLORS_CACHE:-$HOME/.cache/meshcolors}
mkdir -p "$CACHE"

case "$WHICH" in
  4.5) PYVER=3.11; SPEC=${BPY45_SPEC:-bpy==4.5.*} ;;
  5.2) PYVER=3.13; SPEC=${BPY52_SPEC:-bpy==5.2.*} ;;
  *) echo "setup_bpy: unknown Blender '$WHICH' (4.5 or 5.2)" >&2; exit 2 ;;
esac

# An interpreter of the right minor version that can make a venv: the host's python3 (Debian 13
# has 3.13), pyenv's, a versioned one on PATH.
find_python() {
  local c
  for c in python$PYVER python3 /usr/bin/python$PYVER /usr/bin/python3 \
           "$HOME/.pyenv/versions/$PYVER"*/bin/python3; do
    command -v "$c" >/dev/null 2>&1 || continue
    if "$c" -c "import sys, venv, ensurepip; sys.exit(sys.version_info[:2] != tuple(map(int, '$PYVER'.split('.'))))" 2>/dev/null; then
      command -v "$c"; return 0
    fi
  done
  return 1
}

ok_venv() {  # python-of-venv [runner prefix...]
  local py=$1; shift
  "$@" "$py" -c "import bpy, sys; v = bpy.app.version; sys.exit(0 if '%d.%d' % v[:2] == '$WHICH' else 1)" >/dev/null 2>&1
}

VENV_NAME=venv-bpy${WHICH/./}

host_venv() {  # PY: make/check the venv on the host, print its python
  local PY=$1 VENV=$CACHE/$VENV_NAME
  if ! ok_venv "$VENV/bin/python"; then
    echo "setup_bpy: making $VENV with $PY and $SPEC (pip's cache is kept)" >&2
    rm -rf "$VENV"
    "$PY" -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip >&2 || true
    "$VENV/bin/python" -m pip install -q "$SPEC" pytest >&2 || {
      echo "no $SPEC wheel for $("$PY" -V) could be installed"; rm -rf "$VENV"; exit 3; }
    ok_venv "$VENV/bin/python" || { echo "$SPEC installed but 'import bpy' fails"; exit 3; }
  fi
  echo "$VENV/bin/python"
  exit 0
}

trixie_venv() {  # the venv inside the Debian 13 root; prints trixie:PATH, or returns 1
  local ROOT VENV=/opt/$VENV_NAME
  ROOT=$(bash scripts/trixie_root.sh | tail -1) || return 1
  if ! bash scripts/trixie_root.sh run "$VENV/bin/python" -c "import bpy, sys; sys.exit(0 if '%d.%d' % bpy.app.version[:2] == '$WHICH' else 1)" >/dev/null 2>&1; then
    echo "setup_bpy: making $VENV inside $ROOT with $SPEC (pip's cache there is kept)" >&2
    bash scripts/trixie_root.sh run bash -c "rm -rf $VENV && python3 -m venv $VENV && $VENV/bin/python -m pip install -q --upgrade pip && $VENV/bin/python -m pip install -q '$SPEC' pytest" >&2 || return 1
  fi
  echo "trixie:$VENV/bin/python"
  exit 0
}

# bpy 5.2: on the host where the system's python3 is 3.13 (Debian 13), else in the Debian 13
# root (falling back to another Python 3.13 on the host, e.g. pyenv's, where the root cannot be
# made). MESHCOLORS_BPY52_IN_TRIXIE=0: a host Python 3.13 first; =1: the root only.
if [[ $WHICH == 5.2 ]]; then
  mode=${MESHCOLORS_BPY52_IN_TRIXIE:-auto}
  if [[ $mode == auto ]]; then
    mode=1
    /usr/bin/python3 -c "import sys; sys.exit(sys.version_info[:2] != (3, 13))" 2>/dev/null && mode=0
    [[ $mode == 1 ]] && { trixie_venv || true; mode=0; echo "setup_bpy: the Debian 13 root failed; trying a host Python 3.13" >&2; }
  fi
  if [[ $mode == 1 ]]; then
    trixie_venv || { echo "no Python 3.13 here: the Debian 13 root (scripts/trixie_root.sh) could not be made or given bpy 5.2"; exit 3; }
  fi
fi
if PY=$(find_python); then host_venv "$PY"; fi
if [[ $WHICH == 5.2 && ${MESHCOLORS_BPY52_IN_TRIXIE:-auto} == 0 ]]; then
  trixie_venv || true
fi
echo "no Python $PYVER with venv here for bpy $WHICH"
exit 3
