#!/usr/bin/env bash
# The core's wheels for Blender: no OpenImageIO, libstdc++/libgcc static, retagged manylinux by
# `auditwheel repair` (which fails if the module needs any library outside the manylinux set).
#   cp311: Blender 4.2 - 5.0 (Python 3.11)     cp313: Blender 5.1+ (Python 3.13)
# Out: dist/wheels/meshcolors-<v>-cpXY-cpXY-manylinux_*_x86_64.whl and
#      dist/wheels/auditwheel-show-cpXY.txt (what `auditwheel show` printed).
#
#   bash scripts/build_wheels.sh [3.11] [3.13]     (default: both)
# Each wheel is built with a Python of that version that has pip: on the host (pyenv's or the
# system's, e.g. Debian 13's /usr/bin/python3 for 3.13), and for 3.13, where the host has none,
# inside the Debian 13 root of scripts/trixie_root.sh. MESHCOLORS_CP313_IN_TRIXIE=1 builds cp313
# in that root even where the host has a 3.13 (=0: never). Build needs: g++, cmake, libglm-dev.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOTDIR=$PWD
OUT=${WHEEL_DIR:-$ROOTDIR/dist/wheels}
CACHE=${MESHCOLORS_CACHE:-$HOME/.cache/meshcolors}
VERSIONS=("$@"); ((${#VERSIONS[@]})) || VERSIONS=(3.11 3.13)
DEFINES=(-C cmake.define.MESHCOLORS_OIIO=OFF -C cmake.define.MESHCOLORS_STATIC_RUNTIME=ON
         -C cmake.define.MESHCOLORS_TESTS=OFF)
mkdir -p "$OUT"

# auditwheel (and patchelf, which its repair step wants) in a venv of their own, pip's cache kept.
TOOLS=$CACHE/tools-venv
tools_python() {
  local py
  for py in python3.11 python3 /usr/bin/python3; do
    command -v "$py" >/dev/null && "$py" -c "import venv, ensurepip" 2>/dev/null && { echo "$py"; return; }
  done
  echo "build_wheels: no python3 with venv/ensurepip for auditwheel" >&2; exit 1
}
if [[ ! -x $TOOLS/bin/auditwheel ]]; then
  "$(tools_python)" -m venv "$TOOLS"
  "$TOOLS/bin/python" -m pip install -q auditwheel patchelf
fi
auditwheel() { PATH="$TOOLS/bin:$PATH" "$TOOLS/bin/auditwheel" "$@"; }

host_python() {  # X.Y -> a python X.Y with pip on the host, or nothing
  local c
  for c in "python$1" python3 "/usr/bin/python$1" "$HOME/.pyenv/versions/$1"*/bin/python3; do
    command -v "$c" >/dev/null 2>&1 || continue
    "$c" -c "import sys, pip; sys.exit(sys.version_info[:2] != tuple(map(int, '$1'.split('.'))))" 2>/dev/null \
      && { command -v "$c"; return 0; }
  done
  return 1
}

repair() {  # raw-wheel tag
  local raw=$1 tag=$2
  rm -f "$OUT"/meshcolors-*-"$tag"-*.whl
  auditwheel show "$raw" | tee "$OUT/auditwheel-show-$tag.txt"
  auditwheel repair -w "$OUT" "$raw" >"$OUT/auditwheel-repair-$tag.log" 2>&1 || {
    cat "$OUT/auditwheel-repair-$tag.log" >&2; echo "build_wheels: auditwheel repair failed for $raw" >&2; exit 1; }
  local whl; whl=$(ls -t "$OUT"/meshcolors-*-"$tag"-*manylinux*.whl | head -1)
  # What Blender gets: checked again on the repaired wheel.
  auditwheel show "$whl" >"$OUT/auditwheel-show-$tag.txt"
  echo "build_wheels: $whl ($(du -k "$whl" | cut -f1) KiB)"
  cat "$OUT/auditwheel-show-$tag.txt"
}

build_host() {  # X.Y python
  local v=$1 py=$2 tag=cp${1/./}
  local raw=$CACHE/raw-wheels/$tag; rm -rf "$raw"; mkdir -p "$raw"
  echo "build_wheels: $tag with $py ($("$py" -V 2>&1)) on the host ($(. /etc/os-release; echo "$PRETTY_NAME"))"
  "$py" -m pip wheel . --no-deps -w "$raw" "${DEFINES[@]}" \
        -C "build-dir=build-skbuild/blender-{wheel_tag}" >"$raw/build.log" 2>&1 || {
    tail -40 "$raw/build.log" >&2; echo "build_wheels: pip wheel failed ($raw/build.log)" >&2; exit 1; }
  repair "$(ls "$raw"/meshcolors-*.whl)" "$tag"
}

build_trixie() {  # 3.13 inside the Debian 13 root
  local tag=cp313
  local root; root=$(bash scripts/trixie_root.sh | tail -1)
  echo "build_wheels: $tag inside the Debian 13 root $root"
  # The source as git sees it (tracked and untracked-but-not-ignored files), copied in.
  local src=$root/opt/meshcolors-src
  rm -rf "$src"; mkdir -p "$src"
  git ls-files -z --cached --others --exclude-standard | while IFS= read -r -d '' f; do
    [[ -e $f ]] && { mkdir -p "$src/$(dirname "$f")"; cp -p "$f" "$src/$f"; }
  done
  rm -rf "$root/opt/raw-wheels"
  bash scripts/trixie_root.sh run bash -c "cd /opt/meshcolors-src && python3 -m pip wheel . --no-deps -w /opt/raw-wheels $(printf '%q ' "${DEFINES[@]}") -C build-dir=/opt/build-skbuild/{wheel_tag}" \
    >"$CACHE/trixie-wheel-build.log" 2>&1 || {
    tail -40 "$CACHE/trixie-wheel-build.log" >&2; echo "build_wheels: pip wheel failed in the Debian 13 root" >&2; exit 1; }
  repair "$(ls "$root"/opt/raw-wheels/meshcolors-*.whl)" "$tag"
}

up_to_date() {  # tag: a repaired wheel newer than every source file that goes into it
  local whl; whl=$(ls -t "$OUT"/meshcolors-*-"$1"-*manylinux*.whl 2>/dev/null | head -1)
  [[ -n $whl && ${MESHCOLORS_WHEELS_REBUILD:-0} != 1 ]] || return 1
  [[ -z $(find cpp python/meshcolors CMakeLists.txt pyproject.toml -newer "$whl" \
            \( -name '*.cpp' -o -name '*.h' -o -name '*.py' -o -name '*.pyi' -o -name '*.txt' -o -name '*.toml' \) \
            -not -name '_version.py' -print -quit) ]] || return 1
  echo "build_wheels: $(basename "$whl") is up to date (MESHCOLORS_WHEELS_REBUILD=1 rebuilds)"
}

for v in "${VERSIONS[@]}"; do
  case "$v" in 3.11|3.13) ;; *) echo "build_wheels: $v: only 3.11 and 3.13 are Blender Pythons" >&2; exit 2 ;; esac
  up_to_date "cp${v/./}" && continue
  if [[ $v == 3.13 && "${MESHCOLORS_CP313_IN_TRIXIE:-auto}" == 1 ]]; then build_trixie; continue; fi
  if py=$(host_python "$v"); then build_host "$v" "$py"; continue; fi
  if [[ $v == 3.13 && "${MESHCOLORS_CP313_IN_TRIXIE:-auto}" != 0 ]]; then build_trixie; continue; fi
  echo "build_wheels: no Python $v with pip on this machine; cp${v/./} not built" >&2
  exit 3
done
