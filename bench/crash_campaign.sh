#!/usr/bin/env bash
# The long crash campaign (docs/reliability.md): tests/api/crash_campaign.py with many
# random kills, over several seeds; one result line per run.
# Usage: bench/crash_campaign.sh [KILLS_PER_RUN] [RUNS]   (defaults 50 and 3)
set -euo pipefail
source "$(dirname "$0")/../deploy/env.sh"
kills=${1:-50}
runs=${2:-3}
for seed in $(seq 1 "$runs"); do
  /usr/bin/python3 "$GYROCAL_ROOT/tests/api/crash_campaign.py" "$GYROCAL_BUILD/cli/gyrocal" \
    "$GYROCAL_ROOT/api" --kills "$kills" --seed "$seed" 2>&1 | grep '^crash campaign'
done
