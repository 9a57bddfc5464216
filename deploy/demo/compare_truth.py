#!/usr/bin/env python3
"""Measured against true: the demo's results next to the simulator's truth for its IMU.

Usage: compare_truth.py RESULTS_JSON TRUTH_JSON
RESULTS_JSON is `gyrocal result --plan P --json`; TRUTH_JSON is the station truth file
written by `gyrocal sim --truth-dir` (every station of deploy/lab-sim.toml mounts the same
IMU, so any station's file holds its truth). For each quantity the simulator states
exactly, prints the measured value, its expanded uncertainty U (95 %: the server's k from the
metric's effective degrees of freedom, printed beside it), the true value and the normalised
error E = |measured - true| / U: |E| <= 1 is agreement at 95 %. The biases
wander (the simulator's Gauss-Markov bias instability, sigma in the truth file) around the
turn-on value the truth states, so for them U is combined with 2 sigma of that wander.

The dynamic quantities (delay, bandwidth) are printed against the continuous-time model of
the truth file: the simulator runs that filter discretised (bilinear), so they are shown
without E. The bias instability of the Allan fit is the IEEE 952 flicker coefficient, which
the simulator's Gauss-Markov bias only approximates: also without E.
"""
import json
import sys

results = json.load(open(sys.argv[1]))["results"]
dut = json.load(open(sys.argv[2]))["dut"]
measured = {}
for r in results:
    for m in r["metrics"]:
        measured[m["metric"]] = m["quantity"]

gyro, accel, dyn = dut["gyro"], dut["accelerometer"], dut["dynamics"]
axes = "xyz"
rows = []  # (metric, true value, compare with E, sigma of the wander around the true value)
for i, a in enumerate(axes):
    rows.append((f"gyro.bias_{a}_dph", gyro["bias_dph"][i], True, gyro["bias_instability_dph"]))
for i, a in enumerate(axes):
    rows.append((f"accel.bias_{a}_mps2", accel["bias_mps2"][i], True,
                 accel["bias_instability_mps2"]))
for i, a in enumerate(axes):
    for j, b in enumerate(axes):
        rows.append((f"accel.scale_misalignment_{a}{b}", accel["scale_misalignment"][i][j], True, 0))
# The rate table turns the IMU about its z axis: the z gyro's scale factor is M_g[z][z].
rows.append(("rate.scale_factor", gyro["scale_misalignment"][2][2], True, 0))
rows.append(("allan.arw_deg_per_sqrt_h", gyro["arw_deg_per_sqrt_h"], True, 0))
rows.append(("allan.bias_instability_dph", gyro["bias_instability_dph"], False, 0))
rows.append(("response.delay_s", dyn["group_delay_s"], False, 0))
rows.append(("shock.delay_s", dyn["group_delay_s"], False, 0))

print(f"{'metric':34} {'measured':>14} {'U (95 %)':>11} {'k':>5} {'true':>14} {'E':>6}")
worst = 0.0
for metric, truth, with_e, wander in rows:
    q = measured.get(metric)
    if q is None:
        print(f"{metric:34} {'(not reported)':>14} {'':>11} {'':>5} {truth:14.6g}")
        continue
    u = q.get("expanded_uncertainty", 0.0)
    k = q.get("coverage_factor", 0.0)
    e = ""
    if with_e and u > 0:
        en = abs(q["value"] - truth) / (u * u + (2 * wander) ** 2) ** 0.5
        worst = max(worst, en)
        e = f"{en:6.2f}"
    shown = "not eval." if q.get("uncertainty_not_evaluated") else f"{u:11.3g}"
    print(f"{metric:34} {q['value']:14.6g} {shown:>11} {k:5.3g} {truth:14.6g} {e:>6}")
print(f"largest normalised error: {worst:.2f} (|E| <= 1 agrees at 95 %; about 1 in 20 may exceed 1)")
