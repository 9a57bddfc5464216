#!/usr/bin/env bash
# The resident memory of `gyrocal serve` while it records and analyses a long Allan record:
# by default 12 station hours of a 1 kHz rate table carrying a 6-channel IMU at --speed 400
# (108 s of wall time if the machine keeps up). The record streams to its blob as it arrives
# and is analysed from the mapped blob file (docs/architecture.md §3); the server's peak RSS
# (VmHWM) and its RSS over time are read from /proc, and its result is compared with
# `gyrocal analyze allan` on the stored blob (bit for bit). Numbers go to docs/performance.md,
# "Allan record memory".
#
# usage: bench/allan_memory.sh [BUILD_DIR] [DURATION_S] [SPEED] [BLOCK_SAMPLES]
#        (defaults: ./build, 43200, 400, 100 as deploy/lab-sim.toml's rate table; needs
#        /usr/bin/python3 and /usr/bin/time)
# The work directory (lab and server files, the data directory with its ≈ 350 MB blob, the
# logs and rss.csv) is BENCH_DIR, default /tmp/gyrocal-allan-memory; keep it on a real disk.
set -euo pipefail
cd "$(dirname "$0")/.."
source deploy/env.sh  # DDS on loopback
BUILD=${1:-$GYROCAL_BUILD}
DURATION=${2:-43200}
SPEED=${3:-400}
BLOCK=${4:-100}
G="$BUILD/cli/gyrocal"
DIR=${BENCH_DIR:-/tmp/gyrocal-allan-memory}
rm -rf "$DIR"
mkdir -p "$DIR"
PORT=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
STATION="allan_mem_$$"

cat > "$DIR/lab.toml" <<EOF
[lab]
name = "allan memory benchmark"

# A single-axis rate table at 1 kHz (the deploy/lab-sim.toml rate table) in blocks of
# $BLOCK samples, carrying the tactical IMU: dut.ax, dut.ay, dut.az, dut.gx, dut.gy, dut.gz.
[[station]]
id = "$STATION"
kind = "rate_table"
port = $PORT
sample_rate_hz = 1000
block_samples = $BLOCK
[station.dut]
model = "imu"
preset = "tactical"
seed = 2026
EOF
cat > "$DIR/server.toml" <<EOF
[server]
address = "127.0.0.1:0"
data_dir = "$DIR/data"

[[token]]
token = "bench-admin-token"
user = "admin:bench"
role = "admin"

[[token]]
token = "bench-operator-token"
user = "operator:bench"
role = "operator"

[[station]]
id = "$STATION"
kind = "rate_table"
modbus = "127.0.0.1:$PORT"
job_types = ["allan_variance"]
[station.certificate]
number = "BENCH-CERT-$$"
issuer = "lab"
calibrated_on = 2020-01-01
due_on = 2100-01-01
EOF

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

# Starts "$@" in the background with its output in $DIR/$1.log and waits for `pattern`.
start() {  # name pattern command...
  local name=$1 pattern=$2
  shift 2
  "$@" > "$DIR/$name.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 150); do
    grep -q "$pattern" "$DIR/$name.log" && return 0
    sleep 0.1
  done
  echo "$name did not start:" >&2
  cat "$DIR/$name.log" >&2
  exit 1
}
start sim "gyrocal sim: ready" "$G" sim --config "$DIR/lab.toml" --speed "$SPEED"
SIM_PID=${pids[-1]}
start serve "listening on" "$G" serve --config "$DIR/server.toml"
SERVE_PID=${pids[-1]}
export GYROCAL_SERVER
GYROCAL_SERVER=$(sed -n 's/.*listening on \([^ ]*\).*/\1/p' "$DIR/serve.log" | head -1)
GYROCAL_TOKEN=bench-admin-token "$G" models create --model-id bench-imu --kind imu \
  --channel gx:deg/s --channel gy:deg/s --channel gz:deg/s > /dev/null
export GYROCAL_TOKEN=bench-operator-token
DUT=$("$G" duts create --model bench-imu --serial IMU-1 | sed -n 's/^dut_id: //p')

rss_kib() { awk -v k="$2:" '$1 == k { print $2 }' "/proc/$1/status"; }
cpu_s() { awk '{ printf "%.1f", ($14 + $15) / 100 }' "/proc/$1/stat"; }  # USER_HZ = 100
echo "gyrocal serve before the job: VmRSS $(( $(rss_kib "$SERVE_PID" VmRSS) / 1024 )) MiB"

JOB=$("$G" submit --dut "$DUT" --type allan_variance \
  --params "{\"duration_s\": $DURATION, \"channel\": \"gz\"}" --json |
  /usr/bin/python3 -c 'import json, sys; print(json.load(sys.stdin)["job_id"])')
T0=$(date +%s.%N)
SIM_CPU0=$(cpu_s "$SIM_PID")
SERVE_CPU0=$(cpu_s "$SERVE_PID")
echo "wall_s,state,vmrss_kib,rss_anon_kib,rss_file_kib" > "$DIR/rss.csv"
state=QUEUED
record_start="" analysis_start="" done_at=""
while true; do
  now=$(awk -v t0="$T0" -v t="$(date +%s.%N)" 'BEGIN { printf "%.1f", t - t0 }')
  # One read of the status file: the three numbers of one instant.
  awk -v pre="$now,$state" '$1 == "VmRSS:" { r = $2 } $1 == "RssAnon:" { a = $2 }
    $1 == "RssFile:" { f = $2 } END { print pre "," r "," a "," f }' "/proc/$SERVE_PID/status" \
    >> "$DIR/rss.csv"
  new=$("$G" jobs get "$JOB" --json | /usr/bin/python3 -c 'import json, sys; print(json.load(sys.stdin)["state"].replace("JOB_STATE_", ""))')
  if [ "$new" != "$state" ]; then
    echo "$now s: $new"
    case $new in
      RUNNING) record_start=$now ;;
      ANALYZING) analysis_start=$now; SIM_CPU1=$(cpu_s "$SIM_PID"); SERVE_CPU1=$(cpu_s "$SERVE_PID") ;;
    esac
    state=$new
  fi
  case $state in COMPLETED | FAILED | CANCELLED | INTERRUPTED) done_at=$now; break ;; esac
  sleep 0.5
done
if [ -z "$analysis_start" ]; then  # shorter than a poll: not seen
  analysis_start=$done_at
  SIM_CPU1=$(cpu_s "$SIM_PID")
  SERVE_CPU1=$(cpu_s "$SERVE_PID")
fi
HWM=$(rss_kib "$SERVE_PID" VmHWM)
SERVE_CPU2=$(cpu_s "$SERVE_PID")
"$G" jobs get "$JOB" > "$DIR/job.txt"
if [ "$state" != COMPLETED ]; then
  cat "$DIR/job.txt" >&2
  exit 1
fi
"$G" result --job "$JOB" --json > "$DIR/result.json"
kill "$SIM_PID"
wait "$SIM_PID" 2>/dev/null || true
SLIPS=$(grep -h "slipped" "$DIR/sim.log" || echo "none reported: simulated time kept --speed")
HASH=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["raw_data_sha256"][0])' "$DIR/result.json")
BLOB="$DIR/data/blobs/${HASH:0:2}/${HASH:2:2}/$HASH"
/usr/bin/time -f "%e %M" -o "$DIR/cli_time.txt" "$G" analyze allan --input "$BLOB" --json \
  > "$DIR/cli.json"

echo
/usr/bin/python3 - "$DIR" "$BLOB" "$DURATION" "$SPEED" "$BLOCK" "$record_start" "$analysis_start" \
  "$done_at" "$SIM_CPU0" "$SIM_CPU1" "$SERVE_CPU0" "$SERVE_CPU1" "$SERVE_CPU2" "$HWM" \
  "$SLIPS" <<'EOF'
import csv, json, os, sys
(d, blob, duration, speed, block, t_run, t_an, t_done, sim0, sim1, srv0, srv1, srv2, hwm,
 slips) = sys.argv[1:]
duration, t_run, t_an, t_done = float(duration), float(t_run), float(t_an), float(t_done)
mib = lambda kib: int(kib) / 1024
print(f"record: {duration:.0f} station s of a 1 kHz stream of a 6-channel IMU (and the table's "
      f"channels) in blocks of {block} at --speed {speed}; the Allan step keeps dut.gz")
print(f"blob: {os.path.getsize(blob) / 2**20:.0f} MiB")
seen = t_an != t_done
print(f"recording: {t_an - t_run:.1f} s wall (0.5 s polls) = {duration / (t_an - t_run):.0f}x "
      f"real time; sim slips: {slips}")
print(f"cpu while recording: sim {float(sim1) - float(sim0):.0f} s, serve "
      f"{float(srv1) - float(srv0):.0f} s" +
      (f"; serve's analysis {float(srv2) - float(srv1):.1f} s" if seen else
       " (the analysis, shorter than a poll, included)"))
rows = [r for r in csv.DictReader(open(os.path.join(d, "rss.csv"))) if r["vmrss_kib"]]
# While the samples stream: the RUNNING polls but the last, when the checkpoint (fsync, rename,
# hashing the mapped blob) or the analysis may have begun already.
rec = [r for r in rows if r["state"] == "RUNNING"][:-1]
if rec:
    top = max(rec, key=lambda r: int(r["vmrss_kib"]))
    low = min(int(r["vmrss_kib"]) for r in rec)
    print(f"gyrocal serve while recording: VmRSS {mib(low):.0f}-{mib(top['vmrss_kib']):.0f} MiB "
          f"(at the largest: anon {mib(top['rss_anon_kib']):.0f}, file "
          f"{mib(top['rss_file_kib']):.0f}) over {len(rec)} polls")
top = max(rows, key=lambda r: int(r["vmrss_kib"]))
print(f"gyrocal serve largest polled VmRSS: {mib(top['vmrss_kib']):.0f} MiB at {top['wall_s']} s "
      f"({top['state']}: anon {mib(top['rss_anon_kib']):.0f}, file {mib(top['rss_file_kib']):.0f})")
print(f"gyrocal serve VmHWM (peak RSS of the whole run): {mib(hwm):.0f} MiB")
cli_wall, cli_rss = open(os.path.join(d, "cli_time.txt")).read().split()
print(f"gyrocal analyze allan on the blob: {float(cli_wall):.2f} s, peak RSS {mib(cli_rss):.0f} MiB")
server = json.loads(json.load(open(os.path.join(d, "result.json")))["analysis_json"])
cli = json.load(open(os.path.join(d, "cli.json")))
drop = ("input", "software", "decimation")
a = {k: v for k, v in server.items() if k not in drop}
b = {k: v for k, v in cli.items() if k not in drop}
print(f"n_samples {server['n_samples']}, {len(server['tau_s'])} taus, ARW "
      f"{server['noise']['angle_random_walk']['value']:.6g} deg/sqrt(h)")
if a != b:
    print("DIFFERENT: " + ", ".join(k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)))
    sys.exit(1)
print("server result == gyrocal analyze allan on the blob: identical, every number bit for bit")
EOF
