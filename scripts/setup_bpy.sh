#!/usr/bin/env bash
# Virtual environments with the official Blender builds from PyPI ("Blender as a Python module",
# the `bpy` wheel: Blender's own build with its bundled libraries and numpy), for the tests in
# tests/bpy. Kept in ~/.cache/meshcolors (outside the repository) and made once per machine;
# pip's cache is kept too, so the ~400 MB wheel is downloaded once per machine.
#
#   bash scripts/setup_bpy.sh 4.5     prints the venv's python for bpy 4.5 LTS (cp311)
#   bash scripts/setup_bpy.sh 5.2     the same for bpy 5.2 LTS (cp313): on the host where its
#                                     python3 is 3.13 (Debian 13), else inside the Debian 13 root
#                                     of scripts/trixie_root.sh (the path printed is inside it)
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
if PY=$(find_python); then
  VENV=$CACHE/$VENV_NAME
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
fi

if [[ "$WHICH" == 5.2 && "${MESHCOLORS_TRIXIE_ROOT:-1}" == 1 ]]; then
  ROOT=$(bash scripts/trixie_root.sh | tail -1) || { echo "no Python 3.13 here and the Debian 13 root could not be made (scripts/trixie_root.sh)"; exit 3; }
  VENV=/opt/$VENV_NAME
  if ! bash scripts/trixie_root.sh run "$VENV/bin/python" -c "import bpy, sys; sys.exit(0 if '%d.%d' % bpy.app.version[:2] == '5.2' else 1)" >/dev/null 2>&1; then
    echo "setup_bpy: making $VENV inside $ROOT with $SPEC (pip's cache there is kept)" >&2
    bash scripts/trixie_root.sh run bash -c "rm -rf $VENV && python3 -m venv $VENV && $VENV/bin/python -m pip install -q --upgrade pip && $VENV/bin/python -m pip install -q '$SPEC' pytest" >&2 || {
      echo "no $SPEC wheel could be installed in the Debian 13 root"; exit 3; }
  fi
  echo "$VENV/bin/python"
  exit 0
fi
echo "no Python $PYVER with venv here for bpy $WHICH"
exit 3
