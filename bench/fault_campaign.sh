#!/usr/bin/env bash
# The long fault campaign (docs/reliability.md, "Fault campaign"): tests/api/fault_campaign.py
# with several rounds of every fault, over several seeds, then one table fault × job type →
# outcome counts over all of them.
# Usage: bench/fault_campaign.sh [ROUNDS_PER_RUN] [RUNS]   (defaults 5 and 3)
set -euo pipefail
source "$(dirname "$0")/../deploy/env.sh"
rounds=${1:-5}
runs=${2:-3}
out=$(mktemp -d "${TMPDIR:-/tmp}/gyrocal_fault_bench.XXXXXX")  # kept: each run's log and cells
counts=()
for seed in $(seq 1 "$runs"); do
  # A run that breaks a rule exits 1; its cells still go into the table, marked.
  /usr/bin/python3 "$GYROCAL_ROOT/tests/api/fault_campaign.py" "$GYROCAL_BUILD/cli/gyrocal" \
    "$GYROCAL_ROOT/api" --reps "$rounds" --seed "$seed" --counts "$out/$seed.json" \
    >"$out/$seed.log" 2>&1 || echo "run with seed $seed broke a rule (log: $out/$seed.log)"
  grep '^Fault campaign\|^the campaign stopped' "$out/$seed.log" ||
    { tail -40 "$out/$seed.log"; exit 1; }
  [ -f "$out/$seed.json" ] && counts+=("$out/$seed.json")
done
echo "date: $(date -u +%Y-%m-%d), machine: $(nproc) cores, bench/fault_campaign.sh $rounds $runs"
echo "logs: $out"
/usr/bin/python3 "$GYROCAL_ROOT/tests/api/fault_campaign.py" --summarize "${counts[@]}"
