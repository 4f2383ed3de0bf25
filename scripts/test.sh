#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs every test: GoogleTest through ctest, then
# pytest with Debian's /usr/bin/python3 (the core, the build without OpenImageIO in
# build-nooiio/, Debian's Blender), then the tiers against the official Blender builds
# (scripts/test_bpy.sh: the manylinux wheels, the 4.2+ extension, bpy 4.5 LTS and 5.2 LTS), then
# the C++ tests again under AddressSanitizer and UndefinedBehaviorSanitizer (clang, build-asan/)
# and the libFuzzer harness tests/fuzz/fuzz_core for a bounded time. Exits non-zero when any test
# fails, a sanitizer reports, or the fuzzer finds a crash (the input is left in build-asan/crash-*).
#   MESHCOLORS_BPY=0              skip the official-Blender tiers (reported as skipped)
#   MESHCOLORS_SANITIZE_TESTS=0   skip the sanitizer and fuzzing stage
#   FUZZ_SECONDS=60               fuzzing time (0 skips fuzzing)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD=${BUILD_DIR:-build}
(cd "$BUILD" && ctest --output-on-failure -j2 --timeout 600)
# The build for Blender (no OpenImageIO, its own file writers), for tests/python/test_blender_build.py.
cmake -S . -B build-nooiio -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=/usr/bin/python3 -DMESHCOLORS_OIIO=OFF \
      -DMESHCOLORS_TESTS=OFF -DMESHCOLORS_PYTHON_OUTPUT_DIR="$PWD/build-nooiio/python/meshcolors" >/dev/null
cmake --build build-nooiio -j"$(nproc)"
PYTHONPATH="$PWD/python" /usr/bin/python3 -m pytest -q tests --ignore=tests/bpy ${PYTEST_ARGS:-}
bash scripts/test_bpy.sh

if [[ "${MESHCOLORS_SANITIZE_TESTS:-1}" == 1 ]]; then
  ASAN=${ASAN_BUILD_DIR:-build-asan}
  # One clang build serves both: the tests with ASan+UBSan, and the fuzzer (MESHCOLORS_FUZZ adds
  # libFuzzer's coverage instrumentation, which the tests do not mind).
  cmake -S . -B "$ASAN" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
        -DCMAKE_CXX_FLAGS=-gline-tables-only -DMESHCOLORS_SANITIZE=ON -DMESHCOLORS_FUZZ=ON \
        -DMESHCOLORS_PYTHON=OFF >/dev/null
  cmake --build "$ASAN" -j"$(nproc)"
  # Excluded under ASan (20-30x slower there; they run in the Release suite above): the
  # 16384x1-texture and r = 10 stress cases and the blub model round trips.
  (cd "$ASAN" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1 \
     ctest --output-on-failure -j2 --timeout 600 \
       -E 'Stress\.DegenerateTextureSizes|Stress\.MaxLevel|TextureModels\..*blub')
  if [[ "${FUZZ_SECONDS:-60}" != 0 ]]; then
    mkdir -p "$ASAN/fuzz-corpus"
    # Corpus kept between runs in build-asan/fuzz-corpus; tests/fuzz/regressions holds inputs
    # that once found bugs (run first, every time).
    "$ASAN/fuzz_core" -max_total_time="${FUZZ_SECONDS:-60}" -timeout=30 -rss_limit_mb=2048 \
      -artifact_prefix="$ASAN/" -print_final_stats=1 "$ASAN/fuzz-corpus" tests/fuzz/regressions 2>&1 \
      | grep -v -E '^#[0-9]+[[:space:]]+(NEW|REDUCE|pulse)' || { echo "fuzz_core: crash, see $ASAN/crash-*"; exit 1; }
  fi
fi
