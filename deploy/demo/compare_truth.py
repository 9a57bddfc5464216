#!/usr/bin/env python3
"""Measured against true: the demo's results next to the simulator's truth for its IMU.

Usage: compare_truth.py RESULTS_JSON TRUTH_DIR
RESULTS_JSON is `gyrocal result --plan P --json`; TRUTH_DIR is the directory that
`gyrocal sim --truth-dir` wrote (one TRUTH_DIR/<station>.json per station; a path to one of
those files names its directory). Every result is compared with the truth file of the
station it ran on: the stations of deploy/lab-sim.toml mount the same IMU, but each samples
it at its own rate, and the DUT's low-pass is digital, so its dynamics differ by station
(docs/simulator.md, "DUT dynamics").

Every metric of every result is printed once. Either in the table, with the measured value,
its expanded uncertainty U (95 %: the server's coverage factor k from the metric's effective
degrees of freedom, printed beside U), the true value and the normalised error
E = (measured - true) / U (|E| <= 1 agrees at 95 %), or in the list after it that says why
no true value can be stated for it. The true values, all from the station's truth file
(docs/simulator.md, "Truth files"):

- sensitivities: row c of the gyro's I + M_g (c the job's channel gx, gy, gz) times the
  body direction of the table axis, R_mount^T a0; times the low-pass's DC gain for the
  frequency response, times the plateau ratio below for a shock;
- the biases wander (the simulator's Gauss-Markov bias instability, stationary sigma =
  1.0760 B) around the turn-on value the truth states: their U is combined with 2 sigma of
  that wander (marked w). rate.bias is what the output averages to over whole revolutions:
  b_g + (I + M_g)(the axial Earth rate) + G f/g_n, for a vertical table axis;
- response.delay_s and response.bandwidth_3db_hz: the digital DUT's own low-frequency group
  delay and -3 dB frequency (dynamics.group_delay_s, dynamics.bandwidth_3db_hz). The
  response model is analog (docs/methods.md 7.3); on a digital low-pass it has a bias of its
  own, which E then shows (marked m, with the fit's chi2/nu);
- shock delays and sensitivities (docs/methods.md 8.4): the simulated DUT's noiseless output
  to the commanded half-sine, run through the truth's delay and biquad at the station's
  sample rate, evaluated by the method's own definitions - the least-squares time shift
  against the ideal reference rate over [t_s - T + d, t_e + T + d], and the ratio of the
  plateau means; the mean over a job's pulses for shock.delay_s and shock.sensitivity.
"""
import json
import math
import os
import re
import sys

# WGS-84 Earth rate, deg/s; standard gravity of the G matrix, m/s^2; sigma/B of the
# simulator's Gauss-Markov bias instability (docs/simulator.md, "Noise processes").
EARTH_RATE_DPS = 7.292115e-5 * 180 / math.pi
STANDARD_GRAVITY = 9.80665
GM_SIGMA_PER_B = 1.0760
AXES = "xyz"


class NoTruth(Exception):
    """No true value can be stated for a metric; the message says why."""


# ---- the simulated DUT's response to a half-sine shock (docs/simulator.md) -----------------

def dut_response(dynamics, x):
    """The DUT's dynamics on samples x_k = input(t_k - delay): the stated biquad, started in
    steady state at x_0, as the simulator starts it."""
    b, a = dynamics["biquad"]["b"], dynamics["biquad"]["a"]
    y = []
    x1 = x2 = y1 = y2 = x[0]
    for v in x:
        out = b[0] * v + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2
        x2, x1, y2, y1 = x1, v, y1, out
        y.append(out)
    return y


def half_sine_rate(t, start, width):
    """Rate of a half-sine acceleration pulse of unit peak from rest (deg/s per deg/s^2)."""
    tau = t - start
    if tau <= 0:
        return 0.0
    if tau >= width:
        return 2 * width / math.pi
    return width / math.pi * (1 - math.cos(math.pi * tau / width))


def _shift_cost(t, y, width, start, d, window):
    """min over S, b of sum (y_i - S x(t_i - d) - b)^2 over the samples i of `window` (a
    range), summed from the residuals themselves (no cancellation)."""
    xs = [half_sine_rate(t[i] - d, start, width) for i in window]
    ys = [y[i] for i in window]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    cxx = sum((v - mx) ** 2 for v in xs)
    cxy = sum((v - mx) * (w - my) for v, w in zip(xs, ys))
    s = cxy / cxx
    return sum((w - my - s * (v - mx)) ** 2 for v, w in zip(xs, ys))


def shock_truth(dynamics, sample_rate_hz, width, margin=1.0, window=2.0):
    """(delay_s, plateau ratio) the shock method's definitions give on the simulated DUT's
    noiseless response to a half-sine of `width` s: the record the shock_delay job takes
    (max(0.05, 5T) before the pulse, T + 0.15 s from its start), the pulse starting at a
    sample instant, the output in the reference's unit (gain 1 apart from the dynamics)."""
    fs, delay = sample_rate_hz, dynamics["delay_s"]
    start = max(0.05, 5 * width)
    n = int(round((start + width + 0.15) * fs))
    t = [k / fs for k in range(n)]
    y = dut_response(dynamics, [half_sine_rate(tk - delay, start, width) for tk in t])
    end = start + width

    def samples(lo, hi):  # the samples with lo <= t_i <= hi
        return range(max(0, math.ceil(lo * fs - 1e-6)), min(n, math.floor(hi * fs + 1e-6) + 1))

    def mean_over(lo, hi):
        v = [y[i] for i in samples(lo, hi)]
        return sum(v) / len(v)

    before = mean_over(max(0.0, start - (margin + window) * width), start - margin * width)
    after = mean_over(end + margin * width, min(t[-1], end + (margin + window) * width))
    ratio = (after - before) / (2 * width / math.pi)

    # The time shift: a grid of T/40 over +-T, then golden-section search around the best
    # point; the window follows the shift until it no longer moves (the method moves it
    # once, onto the delayed pulse).
    d = 0.0
    for _ in range(5):
        window = samples(start - width + d, end + width + d)

        def cost(shift):
            return _shift_cost(t, y, width, start, shift, window)

        step = width / 40
        best = min((k * step for k in range(-40, 41)), key=cost)
        a, b = best - step, best + step
        g = (math.sqrt(5) - 1) / 2
        c1, c2 = b - g * (b - a), a + g * (b - a)
        f1, f2 = cost(c1), cost(c2)
        while b - a > 1e-13:
            if f1 < f2:
                b, c2, f2 = c2, c1, f1
                c1 = b - g * (b - a)
                f1 = cost(c1)
            else:
                a, c1, f1 = c1, c2, f2
                c2 = a + g * (b - a)
                f2 = cost(c2)
        moved = abs(0.5 * (a + b) - d)
        d = 0.5 * (a + b)
        if moved < 1e-12:
            break
    return d, ratio


# ---- true values per metric -------------------------------------------------------------

def matvec(m, v):
    return [sum(m[i][j] * v[j] for j in range(3)) for i in range(3)]


def transpose(m):
    return [[m[j][i] for j in range(3)] for i in range(3)]


class Job:
    """One result with what its truth needs: the station's truth file, the job's parameters."""

    def __init__(self, result, spec, truth):
        self.result, self.truth = result, truth
        self.type = result.get("type", "").replace("JOB_TYPE_", "").lower()
        self.params = (spec or {}).get(self.type, {})
        self.station = result.get("station_id", "")
        self.dut = truth["dut"]
        self.dyn = self.dut["dynamics"]
        self._shock = {}
        try:
            self.analysis = json.loads(result.get("analysis_json") or "{}")
        except ValueError:
            self.analysis = {}

    def imu(self):
        if self.dut.get("kind") != "imu":
            raise NoTruth(f"the DUT on {self.station} is a {self.dut.get('kind')}; this script "
                          "states the truths of the lab's IMU")
        return self.dut["gyro"], self.dut["accelerometer"]

    def gyro_row(self):
        channel = self.params.get("channel", "out")
        if len(channel) != 2 or channel[0] != "g" or channel[1] not in AXES:
            raise NoTruth(f"channel {channel} is not one of the IMU's gyros gx, gy, gz")
        return AXES.index(channel[1])

    def axis(self):
        """(a0 in the table's base frame, its direction in the body frame)."""
        if len(self.truth["axes"]) != 1:
            raise NoTruth(f"{self.station} has {len(self.truth['axes'])} axes, not one")
        a0 = self.truth["axes"][0]
        return a0, matvec(transpose(self.truth["mount"]), a0)

    def axis_sensitivity(self):
        gyro, _ = self.imu()
        row = gyro["scale_misalignment"][self.gyro_row()]
        _, u = self.axis()
        return sum(row[j] * u[j] for j in range(3))

    def rate_bias(self):
        gyro, _ = self.imu()
        a0, u = self.axis()
        if abs(a0[0]) > 1e-12 or abs(a0[1]) > 1e-12:
            raise NoTruth("stated here for a vertical table axis only (a tilted one turns "
                          "gravity through the IMU's body axes)")
        c = self.gyro_row()
        lat = math.radians(self.truth["site"]["latitude_deg"])
        g = self.truth["site"]["gravity_mps2"]
        axial_dps = a0[2] * EARTH_RATE_DPS * math.sin(lat)  # Earth rate along the axis
        w_body_dph = [3600 * axial_dps * v for v in u]
        f_body_g = [g / STANDARD_GRAVITY * a0[2] * v for v in u]
        dph = (gyro["bias_dph"][c]
               + sum(gyro["scale_misalignment"][c][j] * w_body_dph[j] for j in range(3))
               + sum(gyro["g_sensitivity_dph_per_g"][c][j] * f_body_g[j] for j in range(3)))
        return dph / 3600, GM_SIGMA_PER_B * gyro["bias_instability_dph"] / 3600

    def shock(self, width):
        if width not in self._shock:
            opts = (self.analysis.get("steps") or [{}])[0].get("options", {})
            self._shock[width] = shock_truth(
                self.dyn, self.dyn["sample_rate_hz"], width,
                opts.get("plateau_margin_factor", 1.0), opts.get("plateau_window_factor", 2.0))
        return self._shock[width]

    def pulse_widths(self):
        """Every pulse of the job, by commanded width (the procedure's repeats)."""
        pulses = self.params.get("pulses")
        if not pulses:
            raise NoTruth("the job's pulses are not in the results")
        repeats = int(self.params.get("repeats", 3))
        return [p["width_s"] for p in pulses for _ in range(repeats)]

    def truth_of(self, metric):
        """(true value, sigma of a wander around it, note) or NoTruth."""
        gyro_accel = re.fullmatch(r"(gyro|accel)\.(\w+?)_([xyz]{1,2})(?:_(\w+))?", metric)
        if self.type == "multiposition" and gyro_accel:
            gyro, accel = self.imu()
            sensor, what, idx = gyro_accel.group(1), gyro_accel.group(2), gyro_accel.group(3)
            t = gyro if sensor == "gyro" else accel
            i = [AXES.index(ch) for ch in idx]
            if what == "bias" and sensor == "gyro":
                return t["bias_dph"][i[0]], GM_SIGMA_PER_B * t["bias_instability_dph"], "w"
            if what == "bias":
                return t["bias_mps2"][i[0]], GM_SIGMA_PER_B * t["bias_instability_mps2"], "w"
            if what == "scale_misalignment" and len(i) == 2:
                return t["scale_misalignment"][i[0]][i[1]], 0, ""
            if what == "k2" and sensor == "accel":
                return t["k2_per_mps2"][i[0]], 0, ""
            if what == "g_sensitivity" and sensor == "gyro" and len(i) == 2:
                return t["g_sensitivity_dph_per_g"][i[0]][i[1]], 0, ""
        if metric == "rate.scale_factor":
            return self.axis_sensitivity(), 0, ""
        if metric == "rate.bias":
            value, wander = self.rate_bias()
            return value, wander, "w"
        if metric == "rate.asymmetry_ppm":
            self.imu()
            return 0.0, 0, ""  # the IMU model is linear and symmetric
        if metric == "rate.nonlinearity_ppm":
            raise NoTruth("a largest |residual| (docs/methods.md 5), >= 0 by construction: the "
                          "simulated IMU is linear (true 0), which lies on that bound, so "
                          "(x - 0)/U is no normalised error")
        if metric == "allan.arw_deg_per_sqrt_h":
            return self.imu()[0]["arw_deg_per_sqrt_h"], 0, ""
        if metric == "allan.bias_instability_dph":
            raise NoTruth("the IEEE 952 flicker floor B, which the simulator's Gauss-Markov "
                          "bias (Allan peak 0.6643 B at 120 s) only approximates")
        if metric in ("allan.quantization_deg", "allan.rrw_dph_per_sqrt_h",
                      "allan.rate_ramp_dph2"):
            raise NoTruth("the simulated IMU has no such term; a resolved value is what the "
                          "fit attributes of its Gauss-Markov bias (or white noise) to it")
        if metric == "response.dc_sensitivity":
            return self.axis_sensitivity() * self.dyn["dc_gain"], 0, self.model_note()
        if metric == "response.delay_s":
            return self.dyn["group_delay_s"], 0, self.model_note()
        if metric == "response.bandwidth_3db_hz":
            if self.dyn.get("bandwidth_3db_hz") is None:
                raise NoTruth("the simulated DUT has no low-pass, so no -3 dB frequency")
            return self.dyn["bandwidth_3db_hz"], 0, self.model_note()
        shock = re.fullmatch(r"shock\.(sensitivity|delay_s)(?:_w([0-9.e+-]+)ms)?", metric)
        if shock:
            widths = [float(shock.group(2)) / 1e3] if shock.group(2) else self.pulse_widths()
            values = [self.shock(w) for w in widths]
            if shock.group(1) == "delay_s":
                return sum(v[0] for v in values) / len(values), 0, ""
            s = self.axis_sensitivity()
            return s * sum(v[1] for v in values) / len(values), 0, ""
        raise NoTruth("not known to this script")

    def model_note(self):
        if self.dyn.get("discretisation", "none") == "none":
            return ""
        return "m"

    def reduced_chi2(self):
        model = self.analysis.get("model", {})
        for c in model.get("candidates", []):
            if c.get("model") == model.get("model"):
                return c.get("reduced_chi2")
        return None


def load_truth(truth_dir, station):
    path = os.path.join(truth_dir, station + ".json")
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def main(argv):
    if len(argv) != 3:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    with open(argv[1], encoding="utf-8") as f:
        doc = json.load(f)
    truth_dir = argv[2] if os.path.isdir(argv[2]) else os.path.dirname(argv[2]) or "."
    specs = {j.get("job_id"): j.get("spec", {}) for j in doc.get("plan", {}).get("jobs", [])}

    print("E = (measured - true)/U, U the expanded uncertainty at 95 % (k beside it); |E| <= 1 agrees at 95 %;")
    print("each result against the truth file of its station (TRUTH_DIR/<station>.json)")
    print()
    print(f"  {'metric':34} {'measured':>14} {'U':>11} {'k':>5} {'true':>14} {'E':>7}")
    untold, notes, errors = [], set(), []
    for r in doc.get("results", []):
        try:
            truth = load_truth(truth_dir, r.get("station_id", ""))
        except OSError as e:
            for m in r.get("metrics", []):
                untold.append((f"{m['metric']} (on {r.get('station_id')})",
                               f"no truth file for its station ({e.strerror}: {e.filename})"))
            continue
        job = Job(r, specs.get(r.get("job_id")), truth)
        print(f"{job.type} on {job.station}")
        for m in r.get("metrics", []):
            metric = m["metric"]
            q = m.get("quantity")
            where = f"{metric} ({job.type} on {job.station})"
            if q is None:
                untold.append((where, "not reported by the job (its spec limit went unchecked)"))
                continue
            value, u = q.get("value", 0.0), q.get("expanded_uncertainty", 0.0)
            k = q.get("coverage_factor", 0.0)
            try:
                truth, wander, note = job.truth_of(metric)
            except NoTruth as why:
                untold.append((where, str(why)))
                continue
            if not u > 0:
                untold.append((where, f"true {truth:.6g}, but the job states no uncertainty"))
                continue
            u_e = math.hypot(u, 2 * wander)
            e = (value - truth) / u_e
            errors.append((abs(e), metric, job.station))
            notes.update(note)
            print(f"  {metric:34} {value:14.6g} {u:11.3g} {k:5.2f} {truth:14.6g} {e:+7.2f} {note}"
                  .rstrip())
        if job.model_note() and job.type == "frequency_response":
            chi2 = job.reduced_chi2()
            if chi2 is not None:
                print(f"  (m: the response model's chi2/nu here: {chi2:.4g})")
    print()
    if "w" in notes:
        print("w  U combined with 2 sigma of the Gauss-Markov bias wander (stationary sigma = "
              "1.0760 B) around the turn-on bias the truth states")
    if "m" in notes:
        print("m  true: the digital (bilinear) low-pass the simulator runs; the response model is "
              "analog and describes it only approximately, so E includes the model's own bias "
              "(docs/simulator.md, \"DUT dynamics\")")
    if untold:
        print("no true value stated for:")
        for where, why in untold:
            print(f"  {where}: {why}")
    if errors:
        worst = max(errors)
        over = sum(1 for e in errors if e[0] > 1)
        print(f"largest |E|: {worst[0]:.2f} ({worst[1]} on {worst[2]}); |E| > 1 for {over} of "
              f"{len(errors)} (at 95 % about 1 in 20 may exceed 1)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
