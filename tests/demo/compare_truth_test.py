#!/usr/bin/env python3
"""deploy/demo/compare_truth.py, the demo's "measured against the simulator's truth", against
the truth files of the demo's own lab.

Usage: compare_truth_test.py GYROCAL_BINARY REPO_ROOT
`gyrocal sim` writes the truth files of deploy/lab-sim.toml (its stations on free ports under
per-run ids; the shock table at 20 kHz, so that its dynamics differ from the exciter's and
the shock estimator's noiseless bound is tight). A results file carries every metric key
docs/api.md lists, for deploy/demo/plan.json's five jobs, each on its station, plus one
metric the job did not report. The test fails when

- a printed metric row has no E, or a metric of the results is neither in the table nor in
  the list of metrics without a true value (each with its reason), or a documented key is
  unknown to the script;
- a true value is not its station's: the delay, bandwidth and DC sensitivity of the
  frequency response those the exciter's truth file states, the scale factors row z of the
  IMU's I + M_g, the biases, the ARW (measured = true + U/2 must print E = +0.50, or
  U/(2·√(U² + (2σ)²)) with the bias wander);
- the shock truth is not what the shock method measures: `gyrocal analyze shock` on the
  noiseless record of the simulated DUT (the truth's delay and biquad) must give the delay
  and sensitivity compare_truth states, to the estimator's noiseless bound (docs/methods.md
  8.4: the reference's central differences, (Δt²/6)·π/T plus (πΔt/T)²/6 of the delay).
"""
import json
import math
import os
import re
import subprocess
import sys
import tempfile

binary, root = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(root, "deploy", "demo"))
import compare_truth  # noqa: E402

failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


pid = os.getpid()
tmp = tempfile.mkdtemp(prefix="gyrocal_truth_")
truth_dir = os.path.join(tmp, "lab-truth")

# ---- the lab's truth files ---------------------------------------------------------------
with open(os.path.join(root, "deploy", "lab-sim.toml"), encoding="utf-8") as f:
    lab = f.read()
lab = re.sub(r"(?m)^port = \d+", "port = 0", lab)
lab = re.sub(r'(?m)^id = "(\w+)"', rf'id = "\1_{pid}"', lab)
shock_block = lab.index(f'id = "shock_table_{pid}"')
lab = lab[:shock_block] + re.sub(r"sample_rate_hz = \d+\nblock_samples = \d+",
                                 "sample_rate_hz = 20000\nblock_samples = 1000",
                                 lab[shock_block:], count=1)
lab_path = os.path.join(tmp, "lab.toml")
with open(lab_path, "w", encoding="utf-8") as f:
    f.write(lab)
env = dict(os.environ)
env.setdefault("CYCLONEDDS_URI", '<General><Interfaces><NetworkInterface address="127.0.0.1"/>'
               '</Interfaces><AllowMulticast>false</AllowMulticast></General>')
subprocess.run([binary, "sim", "--config", lab_path, "--truth-dir", truth_dir, "--duration",
                "0.5"], check=True, env=env, stdout=subprocess.DEVNULL, timeout=60)
station = {k: f"{k}_{pid}" for k in ("rate_table", "position_table", "vibration_exciter",
                                     "shock_table")}
truth = {}
for k, sid in station.items():
    with open(os.path.join(truth_dir, sid + ".json"), encoding="utf-8") as f:
        truth[k] = json.load(f)
dyn = {k: t["dut"]["dynamics"] for k, t in truth.items()}
check(dyn["shock_table"]["sample_rate_hz"] == 20000, "the shock table runs at 20 kHz")
check(abs(dyn["vibration_exciter"]["group_delay_s"] - dyn["shock_table"]["group_delay_s"]) > 1e-7,
      "the exciter's and the shock table's DUT dynamics differ")
gyro = truth["rate_table"]["dut"]["gyro"]
accel = truth["rate_table"]["dut"]["accelerometer"]
m_zz = gyro["scale_misalignment"][2][2]

# ---- every documented metric key, per job type ---------------------------------------------
with open(os.path.join(root, "deploy", "demo", "plan.json"), encoding="utf-8") as f:
    plan_jobs = json.load(f)["jobs"]
shock_spec = next(j for j in plan_jobs if j["type"] == "JOB_TYPE_SHOCK_DELAY")["shock_delay"]
widths_ms = sorted({p["width_s"] * 1e3 for p in shock_spec["pulses"]})

with open(os.path.join(root, "docs", "api.md"), encoding="utf-8") as f:
    api = f.read()
section = api[api.index("### Metric keys"):]
section = section[:section.index("\n### ", 5)]
doc_types = {"rate scale factor": "rate_scale_factor", "Allan variance": "allan_variance",
             "multi-position": "multiposition", "frequency response": "frequency_response",
             "shock delay": "shock_delay"}


def expand(key):
    if "{ij}" in key:
        return [k for i in "xyz" for j in "xyz" for k in expand(key.replace("{ij}", i + j, 1))]
    if "{x,y,z}" in key:
        return [k for i in "xyz" for k in expand(key.replace("{x,y,z}", i, 1))]
    if "{T_ms}" in key:
        return [key.replace("{T_ms}", f"{w:g}") for w in widths_ms]
    return [key]


keys = {}
for line in section.splitlines():
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if len(cells) == 2 and cells[0] in doc_types:
        keys[doc_types[cells[0]]] = [k for tok in re.findall(r"`([^`]+)`", cells[1])
                                     for k in expand(tok)]
check(set(keys) == set(doc_types.values()), f"docs/api.md lists keys for every type: {keys}")

# ---- a results file ------------------------------------------------------------------------
# Values whose truth the test knows independently: measured = true + U/2.
known = {  # metric: (true, U, sigma of the wander)
    "response.delay_s": (dyn["vibration_exciter"]["group_delay_s"], 2e-6, 0),
    "response.bandwidth_3db_hz": (dyn["vibration_exciter"]["bandwidth_3db_hz"], 0.2, 0),
    "response.dc_sensitivity": (m_zz, 2e-3, 0),  # vertical axis, identity mount, DC gain 1
    "rate.scale_factor": (m_zz, 2e-5, 0),
    "allan.arw_deg_per_sqrt_h": (gyro["arw_deg_per_sqrt_h"], 1e-3, 0),
    "gyro.bias_y_dph": (gyro["bias_dph"][1], 0.5, 1.0760 * gyro["bias_instability_dph"]),
    "accel.scale_misalignment_zx": (accel["scale_misalignment"][2][0], 2e-5, 0),
}
station_of = {"multiposition": "position_table", "rate_scale_factor": "rate_table",
              "frequency_response": "vibration_exciter", "shock_delay": "shock_table",
              "allan_variance": "rate_table"}
plan = {"jobs": []}
results = []
for n, job in enumerate(plan_jobs, start=1):
    typ = job["type"].replace("JOB_TYPE_", "").lower()
    plan["jobs"].append({"job_id": str(n), "spec": job, "result_id": str(n)})
    metrics = []
    for k in keys[typ]:
        true, u, _ = known.get(k, (None, 0.5, 0))
        value = true + u / 2 if true is not None else 1.0
        metrics.append({"metric": k, "quantity": {"value": value, "expanded_uncertainty": u,
                                                  "standard_uncertainty": u / 2}})
    if typ == "allan_variance":
        metrics.append({"metric": "allan.not_a_reported_metric", "verdict": "NOT_EVALUATED"})
    results.append({"result_id": str(n), "job_id": str(n), "type": job["type"],
                    "station_id": station[station_of[typ]], "metrics": metrics})
results_path = os.path.join(tmp, "results.json")
with open(results_path, "w", encoding="utf-8") as f:
    json.dump({"plan": plan, "results": results}, f)

# ---- the printout --------------------------------------------------------------------------
out = subprocess.run([sys.executable, os.path.join(root, "deploy", "demo", "compare_truth.py"),
                      results_path, truth_dir], check=True, capture_output=True, text=True,
                     timeout=300).stdout
print(out)
# metric, measured, U, k (the server's coverage factor), true, E, note
ROW = re.compile(
    r"^  ([a-z0-9_.]+)\s+(\S+)\s+(\S+)\s+(\d+\.\d\d)\s+(\S+)\s+([+-]\d+\.\d\d)( [a-z]+)?$")
rows, untold, section = {}, {}, "table"
for line in out.splitlines():
    if line.startswith("no true value stated for:"):
        section = "untold"
        continue
    if section == "table" and re.match(r"^  [a-z]", line) and not line.startswith("  metric "):
        m = ROW.match(line)
        check(m is not None, f"a printed metric row has no E: {line!r}")
        if m:
            rows[m.group(1)] = [float(m.group(i)) for i in (2, 3, 5, 6)] + [m.group(7) or ""]
    elif section == "untold" and line.startswith("  "):
        m = re.match(r"^  ([a-z0-9_.]+) \([^)]*\): (.+)$", line)
        check(m is not None and len(m.group(2)) > 10,
              f"a metric without E gives no reason: {line!r}")
        if m:
            untold[m.group(1)] = m.group(2)
every = [m["metric"] for r in results for m in r["metrics"]]
for k in every:
    check((k in rows) != (k in untold), f"{k} is printed once, with E or with a reason")
check("allan.not_a_reported_metric" in untold, "a metric without a quantity is listed")
for k, why in untold.items():
    check("not known to this script" not in why or k == "allan.not_a_reported_metric",
          f"documented key {k} is unknown to the script")
for k in ["response.dc_sensitivity", "response.delay_s", "response.bandwidth_3db_hz",
          "shock.sensitivity", "shock.delay_s"] + [f"shock.{q}_w{w:g}ms" for w in widths_ms
                                                  for q in ("sensitivity", "delay_s")]:
    check(k in rows, f"{k} has an E")
for k, (true, u, wander) in known.items():
    if k not in rows:
        continue
    measured, u_printed, true_printed, e, _ = rows[k]
    check(math.isclose(true_printed, true, rel_tol=1e-5), f"{k}: true {true_printed} is {true}")
    want = u / 2 / math.hypot(u, 2 * wander)
    check(abs(e - want) <= 0.006, f"{k}: E {e:+.2f}, want {want:+.3f}")
# Each row's E is its own columns' (printed to 6 digits), where no wander enters.
for k, (measured, u, true, e, note) in rows.items():
    if "w" not in note:
        check(abs(e - (measured - true) / u) <= 0.006 + 2e-6 * (abs(measured) + abs(true)) / u,
              f"{k}: E {e} from its columns")

# ---- the shock truth against the shock estimator on noiseless records ------------------------
fs = dyn["shock_table"]["sample_rate_hz"]
d_sh = dyn["shock_table"]
b, a = d_sh["biquad"]["b"], d_sh["biquad"]["a"]
for p in shock_spec["pulses"]:
    w, peak = p["width_s"], p["peak_dps2"]
    start = max(0.05, 5 * w) + 0.37 / fs  # off the sample grid, as a real pulse
    n = int(round((start + w + 0.15) * fs))
    c = peak * w / math.pi

    def angle(t):
        tau = t - start
        if tau <= 0:
            return 0.0
        if tau >= w:
            return c * w + 2 * c * (tau - w)
        return c * (tau - w / math.pi * math.sin(math.pi * tau / w))

    def rate(t):
        tau = t - start
        return 0.0 if tau <= 0 else 2 * c if tau >= w else c * (1 - math.cos(math.pi * tau / w))

    # The DUT: the stated delay and biquad (direct form, at rest), gain m_zz.
    y, x1, x2, y1, y2 = [], 0.0, 0.0, 0.0, 0.0
    for k in range(n):
        x0 = rate(k / fs - d_sh["delay_s"])
        y0 = b[0] * x0 + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2
        x2, x1, y2, y1 = x1, x0, y1, y0
        y.append(m_zz * y0)
    rec = os.path.join(tmp, f"shock_{w:g}.csv")
    with open(rec, "w", encoding="utf-8") as f:
        f.write("t,angle,output\n")
        for k in range(n):
            f.write(f"{k / fs!r},{angle(k / fs)!r},{y[k]!r}\n")
    est = json.loads(subprocess.run([binary, "analyze", "shock", "--input", rec, "--min-width-s",
                                     str(w / 2), "--json"], check=True, capture_output=True,
                                    text=True).stdout)["pulses"][0]
    d_true, ratio = compare_truth.shock_truth(d_sh, fs, w)
    dt = 1 / fs
    bound = dt * dt / 6 * math.pi / w + (math.pi * dt / w) ** 2 / 6 * d_true + 3e-11
    print(f"shock {w * 1e3:g} ms: estimator {est['delay_s']:.9g} s, truth {d_true:.9g} s "
          f"(bound {bound:.2g} s); sensitivity {est['sensitivity']:.12g} vs "
          f"{m_zz * ratio:.12g}")
    check(abs(est["delay_s"] - d_true) <= bound, f"shock {w} s: delay within the noiseless bound")
    check(d_true > d_sh["group_delay_s"], f"shock {w} s: the LS shift exceeds the group delay")
    # Plateau means of a settled output: exact but for the transient left in the windows,
    # bounded by the output's largest departure from its final value there.
    after0 = start + w + w  # the after-window starts m·T = T after the pulse
    transient = max(abs(v / (m_zz * 2 * c) - 1) for k, v in enumerate(y) if k / fs >= after0)
    check(abs(est["sensitivity"] - m_zz * ratio) <= 1e-9 + transient,
          f"shock {w} s: sensitivity within the noiseless bound")
    key = f"shock.delay_s_w{w * 1e3:g}ms"
    if key in rows:
        check(math.isclose(rows[key][2], d_true, rel_tol=1e-5), f"{key}: printed true {d_true}")

if failures:
    print(f"{len(failures)} failure(s)")
    sys.exit(1)
print("compare_truth: every printed metric has an E or a reason; truths are the stations' own")
