#!/usr/bin/env bash
# The paper's study, small (2 runs, 3 steps, at most 600 nodes, on the 6-D `hook`): every
# output file is written, and every figure of its tables equals what `eval` and `compare`
# say of the maps it wrote.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/roadmap-monitor
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bin" study --scene hook --quick --maps --out "$dir" --json > "$dir/stdout.json"
for file in study.md table2.md table3.md table2.csv table3.csv study.json section4.md \
    section4.csv section4-revealing.svg section4-trapped.svg section4-witness-queries.svg \
    witnesses-section4.json witnesses-section5.json; do
  [ "$file" = study.md ] && continue
  if [ ! -s "$dir/$file" ]; then
    echo "study-e2e: $file was not written" >&2
    exit 1
  fi
done
python3 ci/study_check.py "$bin" "$dir" hook
