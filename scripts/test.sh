#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs every test: GoogleTest through ctest, then
# pytest with Debian's /usr/bin/python3 (the core, the build without OpenImageIO in
# build-nooiio/, Debian's Blender), then the tiers against the official Blender builds
# (scripts/test_bpy.sh: the manylinux wheels, the 4.2+ extension, bpy 4.5 LTS and 5.2 LTS), then
# the C++ tests again under AddressSanitizer and UndefinedBehaviorSanitizer (clang, build-asan/)
# and the libFuzzer harnesses tests/fuzz/fuzz_core and fuzz_image for a bounded time. Exits
# non-zero when any test fails, a sanitizer reports, or a fuzzer finds a crash (the input is left
# in build-asan/crash-*).
#   MESHCOLORS_BPY=0              skip the official-Blender tiers (reported as skipped)
#   MESHCOLORS_SANITIZE_TESTS=0   skip the sanitizer and fuzzing stage
#   FUZZ_SECONDS=60               fuzzing time in all (0 skips fuzzing): 2/3 fuzz_core, 1/3 fuzz_image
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
  FUZZ=${FUZZ_SECONDS:-60}
  if [[ "$FUZZ" != 0 ]]; then
    # Corpora kept between runs in build-asan/fuzz-corpus-*; the checked-in seeds
    # (tests/fuzz/corpus/*, real small meshes and image files, made by tests/fuzz/make_corpus.py)
    # and tests/fuzz/regressions (inputs that once found bugs) are read first, every time.
    fuzz() {  # harness, seconds, seed folders...
      local name=$1 seconds=$2
      shift 2
      local log="$ASAN/fuzz-$name.log" status=0 env=()
      mkdir -p "$ASAN/fuzz-corpus-$name"
      # OpenImageIO 2.4's PNG reader leaks a string on damaged files (libpng longjmp()s over it):
      # suppressed by name, which needs full stacks for allocations.
      [[ $name == image ]] && env=(ASAN_OPTIONS=fast_unwind_on_malloc=0 LSAN_OPTIONS=suppressions="$PWD/tests/fuzz/lsan.supp")
      env "${env[@]}" "$ASAN/fuzz_$name" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -artifact_prefix="$ASAN/" \
        -print_final_stats=1 "$ASAN/fuzz-corpus-$name" "$@" > "$log" 2>&1 || status=$?
      grep -v -E '^#[0-9]+[[:space:]]+(NEW|REDUCE|pulse)|^libpng (error|warning)' "$log" || true
      if [[ $status != 0 ]]; then echo "fuzz_$name: crash, see $ASAN/crash-* and $log"; exit 1; fi
    }
    fuzz core $(( FUZZ * 2 / 3 > 1 ? FUZZ * 2 / 3 : 1 )) tests/fuzz/corpus/core tests/fuzz/regressions
    fuzz image $(( FUZZ / 3 > 1 ? FUZZ / 3 : 1 )) tests/fuzz/corpus/image
  fi
fi
