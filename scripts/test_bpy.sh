#!/usr/bin/env bash
# The tiers against the official Blender builds (tests/bpy), as scripts/test.sh runs them:
#  1. the core's wheels for Blender (scripts/build_wheels.sh: cp311 and cp313, manylinux,
#     checked by auditwheel) and the 4.2+ extension zip from them (scripts/build_addon.py, built
#     and validated by Blender's own extension tool);
#  2. bpy 4.5 LTS (Python 3.11) and bpy 5.2 LTS (Python 3.13) venvs (scripts/setup_bpy.sh; pip's
#     cache kept, so the wheels are downloaded once per machine); 5.2 runs on the host where it
#     has a Python 3.13, else inside the Debian 13 root (scripts/trixie_root.sh);
#  3. pytest tests/bpy with each venv's python.
# Prints one line per tier: which Blender and Python ran and the result, or why it was skipped.
#   MESHCOLORS_BPY=0                skip these tiers (reported)
#   MESHCOLORS_BPY_VERSIONS="4.5"   only these (default "4.5 5.2")
# Exits non-zero when a tier that ran failed, or when 4.5 (the LTS the issue requires) could not run.
set -uo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
SUMMARY=()
FAIL=0
say() { echo "bpy tier: $*"; SUMMARY+=("$*"); }
finish() {
  rm -f "${ZIP:-/nonexistent}.built-this-run"
  echo "---- official Blender (bpy) tiers ----"
  local l; for l in "${SUMMARY[@]}"; do echo "  $l"; done
  exit $FAIL
}

if [[ "${MESHCOLORS_BPY:-1}" == 0 ]]; then say "skipped (MESHCOLORS_BPY=0)"; finish; fi
if [[ $(uname -m) != x86_64 || $(uname -s) != Linux ]]; then
  say "skipped: the wheels and bpy tiers are for Linux x86-64 only (this is $(uname -s) $(uname -m))"; finish
fi

VERSIONS=${MESHCOLORS_BPY_VERSIONS:-4.5 5.2}
# The wheels: cp311 for 4.5 (required), cp313 for 5.2 (where it cannot be built, that tier is
# skipped with the reason).
RUN=()
for v in $VERSIONS; do
  py=3.11; [[ $v == 5.2 ]] && py=3.13
  if bash scripts/build_wheels.sh "$py"; then
    RUN+=("$v")
  elif [[ $v == 4.5 ]]; then
    say "FAILED: building the cp311 wheel (scripts/build_wheels.sh 3.11)"; FAIL=1
  else
    say "Blender $v: skipped: no cp${py/./} wheel could be built (scripts/build_wheels.sh $py, see above)"
  fi
done
VERSIONS=${RUN[*]:-}
VERSION=$(sed -n 's/^project(meshcolors VERSION \([0-9.]*\).*/\1/p' CMakeLists.txt)
ZIP=$REPO/dist/mesh_colors-$VERSION-linux_x64.zip

for v in $VERSIONS; do
  if ! out=$(bash scripts/setup_bpy.sh "$v"); then
    reason=$(echo "$out" | tail -1)
    say "Blender $v: skipped: $reason"
    [[ $v == 4.5 ]] && FAIL=1
    continue
  fi
  py=$(echo "$out" | tail -1)
  # The extension zip, with Blender's extension tool (from the first bpy venv); a second or two.
  if [[ ! -f $ZIP.built-this-run ]]; then
    /usr/bin/env python3 scripts/build_addon.py --extension-only --out dist || {
      say "FAILED: building the extension zip"; FAIL=1; finish; }
    touch "$ZIP.built-this-run"
  fi
  log=$(mktemp)
  args=(-m pytest -q -p no:cacheprovider --confcutdir=tests/bpy tests/bpy -rs ${PYTEST_BPY_ARGS:-})
  if [[ $py == trixie:* ]]; then
    py=${py#trixie:}
    where="in the Debian 13 root"
    bind=$REPO; [[ -d $REPO/../shared ]] && bind="$bind:$(cd "$REPO/../shared" && pwd)"
    MESHCOLORS_TRIXIE_BIND=$bind bash scripts/trixie_root.sh run env MESHCOLORS_BPY_REQUIRE=1 \
      MESHCOLORS_EXTENSION_ZIP="$ZIP" HOME=/root bash -c "cd '$REPO' && '$py' ${args[*]}" 2>&1 \
      | grep -v -E '^(Fra:|Saved:|Time:)' | tee "$log"
    rc=${PIPESTATUS[0]}
  else
    where="on the host"
    (MESHCOLORS_BPY_REQUIRE=1 MESHCOLORS_EXTENSION_ZIP="$ZIP" PYTHONPATH= "$py" "${args[@]}") 2>&1 \
      | grep -v -E '^(Fra:|Saved:|Time:)' | tee "$log"
    rc=${PIPESTATUS[0]}
  fi
  head=$(grep -m1 '^bpy tier:' "$log" | sed 's/^bpy tier: //')
  tail=$(grep -E '[0-9]+ (passed|failed)' "$log" | tail -1)
  if [[ $rc == 0 ]]; then
    say "$head, $where: $tail"
  else
    say "FAILED $head, $where: ${tail:-pytest exit $rc}"; FAIL=1
  fi
  rm -f "$log"
done
finish
