#!/usr/bin/env bash
# The main job for now (README): builds gyrocal, simulates a tactical-grade gyro's static
# record and an analog FOG's rate-table steps and analyses both offline; then runs the
# simulated lab (Modbus TCP + DDS on loopback), records a sine on the vibration exciter
# and a half-sine shock on the shock table through it, and analyses those.
# A later issue turns this into the full service on the simulated lab.
# Usage: deploy/demo.sh [output directory, default ./demo-out]
set -euo pipefail
source "$(dirname "$0")/env.sh"
"$GYROCAL_ROOT/deploy/install-deps.sh"
echo "== building (Release) =="
gyrocal_build --target gyrocal
G="$GYROCAL_BUILD/cli/gyrocal"
OUT=${1:-$PWD/demo-out}
mkdir -p "$OUT"

echo
echo "== a tactical gyro at rest: 2 h at 100 Hz (720 000 samples) =="
"$G" synth static --preset tactical --duration 7200 --rate 100 --seed 7 \
  --output "$OUT/static.npy" --truth "$OUT/static-truth.json"
echo "true parameters: $OUT/static-truth.json"
"$G" analyze allan --input "$OUT/static.npy" --rate 100 --taus octave
"$G" analyze allan --input "$OUT/static.npy" --rate 100 --taus log:60 --json > "$OUT/allan.json"
echo "(JSON with log:60 taus: $OUT/allan.json)"

echo
echo "== an analog FOG (mV out) on a rate table: +-1..400 deg/s, 10 s per step =="
"$G" synth rate --preset fog-analog --rates 1,2,5,10,20,50,100,200,400 --dwell 10 --seed 7 \
  --output "$OUT/steps.csv" --truth "$OUT/steps-truth.json"
"$G" analyze rate --input "$OUT/steps.csv" --poly
"$G" analyze rate --input "$OUT/steps.csv" --json > "$OUT/rate.json"
echo
echo "== the simulated lab (deploy/lab-sim.toml) at 10x real time =="
"$G" sim --config "$GYROCAL_ROOT/deploy/lab-sim.toml" --speed 10 --truth-dir "$OUT/lab-truth" \
  --duration 60 > "$OUT/sim.log" &
SIM=$!
trap 'kill $SIM 2>/dev/null || true' EXIT
for _ in $(seq 50); do grep -q "ready" "$OUT/sim.log" 2>/dev/null && break; sleep 0.1; done
cat "$OUT/sim.log"
echo "(true parameters of every station and DUT: $OUT/lab-truth/)"

echo
echo "== vibration exciter: 20 Hz, 1 deg; tactical gyro with a 400 Hz 2nd-order response and 0.6 ms delay =="
"$G" record --station vibration_exciter --port 15022 --sine 20:1 --wait-settled --duration 2 \
  --select reference=table.axis0.angle,output=dut.out --output "$OUT/sine20.csv"
"$G" analyze sine --input "$OUT/sine20.csv" --frequency 20 --reference angle --dut rate

echo
echo "== shock table: 8000 deg/s^2 for 20 ms, raw quadrature encoder (0.1 deg pitch) =="
"$G" record --station shock_table --port 15023 --shock 8000:0.02 --pre 0.05 --duration 0.6 \
  --select ux=encoder.ux,uy=encoder.uy,output=dut.out --output "$OUT/shock.csv"
"$G" analyze shock --input "$OUT/shock.csv" --reference quadrature --grating-pitch-deg 0.1

kill $SIM 2>/dev/null || true
wait $SIM 2>/dev/null || true
echo
echo "demo outputs in $OUT"
