#!/usr/bin/env bash
# The main job (README): the calibration service on the simulated lab.
#
# Installs the Debian packages if missing, builds gyrocal, starts the simulated lab
# (`gyrocal sim`, deploy/lab-sim.toml: four turntables on loopback Modbus TCP + DDS, one
# tactical IMU mounted on each) and the server (`gyrocal serve`, deploy/gyrocal-server.toml,
# embedded SQLite under the output directory). Then, through the gRPC API with the gyrocal
# CLI: registers a DUT model with spec limits and the IMU's noise model (docs/api.md "Noise
# model") and a DUT, submits a plan with all five job types, follows it live, prints every
# result with its verdict and the plan's overall verdict, stops the server and checks the
# records with `gyrocal verify`.
#
# Usage: deploy/demo.sh [output directory, default ./demo-out]
# Environment: GYROCAL_DEMO_SPEED (simulated time per real second, default 10).
set -euo pipefail
source "$(dirname "$0")/env.sh"
"$GYROCAL_ROOT/deploy/install-deps.sh"
echo "== building (Release) =="
gyrocal_build --target gyrocal
G="$GYROCAL_BUILD/cli/gyrocal"
OUT=${1:-$PWD/demo-out}
SPEED=${GYROCAL_DEMO_SPEED:-10}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
rm -rf "$OUT/data" "$OUT/lab-truth"
START=$(date +%s)

# The example tokens of deploy/gyrocal-server.toml (replace them for real use).
ADMIN=example-admin-token OPERATOR=example-operator-token QA=example-qa-token
export GYROCAL_SERVER=127.0.0.1:50051

port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
for port in 15020 15021 15022 15023 50051; do
  if port_busy "$port"; then
    echo "demo: port $port on 127.0.0.1 is in use (another gyrocal sim or serve running?); stop it first" >&2
    exit 1
  fi
done

SIM="" SERVE=""
cleanup() {
  [ -n "$SERVE" ] && kill "$SERVE" 2>/dev/null || true
  [ -n "$SIM" ] && kill "$SIM" 2>/dev/null || true
  wait 2>/dev/null || true
}
trap cleanup EXIT
# wait_for FILE PATTERN SECONDS PID: until PATTERN is in FILE, or the process is gone.
wait_for() {
  for _ in $(seq $(($3 * 10))); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    kill -0 "$4" 2>/dev/null || break
    sleep 0.1
  done
  echo "demo: '$2' did not appear in $1:" >&2
  cat "$1" >&2
  exit 1
}

echo
echo "== the simulated lab (deploy/lab-sim.toml) at ${SPEED}x real time =="
"$G" sim --config "$GYROCAL_ROOT/deploy/lab-sim.toml" --speed "$SPEED" \
  --truth-dir "$OUT/lab-truth" > "$OUT/sim.log" 2>&1 &
SIM=$!
wait_for "$OUT/sim.log" "ready" 20 "$SIM"
cat "$OUT/sim.log"
echo "(the IMU's true error parameters: $OUT/lab-truth/rate_table.json, key \"dut\")"

echo
echo "== the server (deploy/gyrocal-server.toml, data in $OUT/data) =="
"$G" serve --config "$GYROCAL_ROOT/deploy/gyrocal-server.toml" --data-dir "$OUT/data" \
  > "$OUT/serve.log" 2>&1 &
SERVE=$!
wait_for "$OUT/serve.log" "listening on" 30 "$SERVE"
grep "listening on" "$OUT/serve.log"
"$G" stations --token "$QA"

echo
echo "== register the DUT model (admin) and the DUT (operator) =="
"$G" models create --file "$GYROCAL_ROOT/deploy/demo/model.json" --token "$ADMIN"
DUT=$("$G" duts create --model demo-imu --serial DEMO-IMU-0001 --token "$OPERATOR" |
  tee /dev/stderr | awk '/^dut_id:/ {print $2}')

echo
echo "== submit a plan: multiposition, rate scale factor, Allan, frequency response, shock =="
PLAN=$("$G" submit --dut "$DUT" --plan "$GYROCAL_ROOT/deploy/demo/plan.json" \
  --request-id "demo-$(date +%s)" --token "$OPERATOR" | tee /dev/stderr |
  awk '/^plan_id:/ {print $2}')

echo
echo "== live progress (one IMU: its jobs run one after another, each on its station) =="
WATCH=0
"$G" watch --plan "$PLAN" --token "$OPERATOR" || WATCH=$?

echo
echo "== results =="
"$G" result --plan "$PLAN" --token "$QA"
"$G" result --plan "$PLAN" --json --token "$QA" > "$OUT/results.json"
echo "(every result as JSON: $OUT/results.json)"

echo
echo "== measured against the simulator's truth for this IMU (each job: its station's) =="
python3 "$GYROCAL_ROOT/deploy/demo/compare_truth.py" "$OUT/results.json" "$OUT/lab-truth"

echo
echo "== a trend: rate.scale_factor of model demo-imu =="
"$G" trend --model demo-imu --metric rate.scale_factor --token "$QA"

echo
echo "== stop the server, then verify the records =="
kill -TERM "$SERVE"
wait "$SERVE" || true
SERVE=""
tail -n 1 "$OUT/serve.log"
"$G" verify --data-dir "$OUT/data"
kill -TERM "$SIM" 2>/dev/null || true
wait "$SIM" 2>/dev/null || true
SIM=""

echo
echo "demo finished in $(($(date +%s) - START)) s (after the build); outputs in $OUT"
if [ "$WATCH" -ne 0 ]; then
  echo "demo: a job of the plan failed or was cancelled (see above and $OUT/serve.log)" >&2
  exit 1
fi
