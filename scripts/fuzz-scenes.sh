#!/usr/bin/env bash
# Fuzzes scene loading and short runs for about ten minutes: the property test of
# tests/fuzz.rs with many more cases than `cargo test` runs, in rounds of fresh random
# seeds until the time is up, and prints how many mutated scenes it tried.
# Usage: scripts/fuzz-scenes.sh [SECONDS]   (honours CARGO_TARGET_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
bin=$(cargo test --release --test fuzz --no-run --message-format=json 2>/dev/null |
  python3 -c 'import json,sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "fuzz":
        print(m["executable"])')
end=$(( $(date +%s) + seconds ))
rounds=0
per_round=20000
while [ "$(date +%s)" -lt "$end" ]; do
  PROPTEST_CASES=$per_round "$bin" --quiet >/dev/null
  rounds=$((rounds + 1))
done
echo "fuzzed $((rounds * per_round)) mutated scenes in ${seconds} s without a panic or a hang"
