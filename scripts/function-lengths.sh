#!/usr/bin/env bash
# Lists function lengths (lines from the signature to the closing brace, lambdas counted
# in their enclosing function) outside tests, longest first, with the counts over 100
# and over 60 lines (issue 13). Uses universal-ctags.
#   scripts/function-lengths.sh [MIN_LINES=60] [DIR...]   (default dirs: core graph api server tools bench fuzz)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
min=${1:-60}
shift || true
dirs=${*:-core graph api server tools bench fuzz}
# shellcheck disable=SC2086
find $dirs -name '*.cc' -o -name '*.h' | sort |
  ctags --output-format=json --kinds-C++=f --fields=+ne --language-force=C++ -L - -f - |
  python3 -c '
import json, sys
min_lines = int(sys.argv[1])
rows = []
for line in sys.stdin:
    t = json.loads(line)
    if "end" not in t: continue
    name = (t["scope"] + "::" if t.get("scopeKind") in ("class", "struct") else "") + t["name"]
    rows.append((t["end"] - t["line"] + 1, name, t["path"], t["line"]))
rows.sort(key=lambda r: (-r[0], r[2], r[3]))
for n, name, path, line in rows:
    if n > min_lines: print(f"{n:5d}  {name}  {path}:{line}")
print(f"functions: {len(rows)}; over 100 lines: {sum(r[0] > 100 for r in rows)}; over 60 lines: {sum(r[0] > 60 for r in rows)}")
' "$min"
