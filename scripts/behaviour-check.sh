#!/usr/bin/env bash
# Behaviour check for refactors (issue 13): two `mograph` binaries must build the same
# graphs and synthesize the same motion.
#   scripts/behaviour-check.sh BEFORE_BIN AFTER_BIN [WORK_DIR]
# For each shared data folder (cmu, cmu_daz, cmu_max, cmu_amc2bvh under $MOGRAPH_DATA,
# default ../shared/data/bvh next to the repository) both binaries run `mograph build`;
# every graph-file section must be byte-equal, the report (STAT) equal but for its wall
# times (scripts/graph_sections.py diff). On the cmu/ graph both binaries then run
# `mograph synth` on the four named quality paths (tests/path_suite.h: straight, turn,
# S curve, circle), graph search and motion matching, with a deadline long enough never
# to cut the search: the BVH must be byte-identical. Exit 0 when everything matched.
set -euo pipefail
if [ $# -lt 2 ]; then sed -n 2,11p "$0"; exit 2; fi
BEFORE=$(realpath "$1")
AFTER=$(realpath "$2")
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
DATA=${MOGRAPH_DATA:-$HERE/../../shared/data/bvh}
WORK=${3:-$(mktemp -d /tmp/behaviour-check.XXXXXX)}
mkdir -p "$WORK"
FOLDERS=${BEHAVIOUR_FOLDERS:-"cmu cmu_daz cmu_max cmu_amc2bvh"}
fail=0

for f in $FOLDERS; do
  for side in before after; do
    bin=$BEFORE; [ $side = after ] && bin=$AFTER
    "$bin" build --bvh "$DATA/$f" --out "$WORK/$f.$side.graph" > "$WORK/$f.$side.build.log" 2>&1 ||
      { echo "$f: $side build failed (see $WORK/$f.$side.build.log)"; fail=1; continue 2; }
  done
  echo "== $f: graph sections"
  python3 "$HERE/graph_sections.py" diff "$WORK/$f.before.graph" "$WORK/$f.after.graph" | sed 's/^/   /' ||
    fail=1
done

if [ -f "$WORK/cmu.before.graph" ]; then
  python3 "$HERE/graph_sections.py" paths "$WORK/cmu.before.graph" "$WORK/paths" > /dev/null
  echo "== cmu: synth (byte-identical BVH)"
  for method in graph_search motion_matching; do
    for p in straight turn s_curve circle; do
      for side in before after; do
        bin=$BEFORE; [ $side = after ] && bin=$AFTER
        "$bin" synth --graph "$WORK/cmu.$side.graph" --path "$WORK/paths/$p.json" --method $method \
          --deadline-ms 600000 --out "$WORK/$method.$p.$side.bvh" > "$WORK/$method.$p.$side.log" 2>&1 ||
          { echo "   $method $p: $side synth failed (see $WORK/$method.$p.$side.log)"; fail=1; continue 2; }
      done
      if cmp -s "$WORK/$method.$p.before.bvh" "$WORK/$method.$p.after.bvh"; then
        echo "   $method $p: identical ($(wc -c < "$WORK/$method.$p.after.bvh") bytes, $(grep -m1 '^Frames:' "$WORK/$method.$p.after.bvh"))"
      else
        echo "   $method $p: BVH DIFFERS"; fail=1
      fi
    done
  done
fi
[ $fail = 0 ] && echo "behaviour check: all equal" || echo "behaviour check: DIFFERENCES (files in $WORK)"
exit $fail
