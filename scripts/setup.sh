#!/usr/bin/env bash
# Installs what is missing (Debian/Ubuntu packages only) and builds Release into build/.
# The Python module lands in python/meshcolors/. Uses Debian's /usr/bin/python3, the one
# Blender runs on, never whichever python3 comes first on PATH.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(cmake g++ make pybind11-dev libglm-dev libopenimageio-dev python3-dev python3-numpy
          python3-pytest python3-hypothesis python3-openimageio googletest libgtest-dev
          python3-pip python3-venv  # pip wheel / venvs with the system python (Debian 13: 3.13)
          clang libclang-rt-dev)  # the ASan/UBSan and libFuzzer stage of scripts/test.sh
# (Debian 12 ships libFuzzer and the sanitizer runtimes apart from clang, in libclang-rt-dev.)
if [[ "${MESHCOLORS_WITH_BLENDER:-1}" == 1 ]]; then PACKAGES+=(blender xvfb xauth); fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

BUILD=${BUILD_DIR:-build}
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=/usr/bin/python3 ${CMAKE_ARGS:-} >/dev/null
cmake --build "$BUILD" -j"$(nproc)"
