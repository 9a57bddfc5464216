#include "gyrocal/analysis/frequency_response.h"

#include <fmt/format.h>

#include <cmath>
#include <utility>

namespace gyrocal::analysis {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kRadToDeg = 57.295779513082320876798154814105;

double WrapDeg(double deg) {
  double w = std::remainder(deg, 360.0);
  if (w <= -180.0) w += 360.0;
  return w;
}

Status ValidateChannels(SampleView t, SampleView ref, SampleView out) {
  if (t.size() != ref.size() || t.size() != out.size()) {
    return InvalidArgumentError(
        fmt::format("the channels differ in length: t {}, reference {}, output {}", t.size(),
                    ref.size(), out.size()));
  }
  for (std::size_t i = 0; i < t.size(); ++i) {
    for (const auto& [name, v] :
         {std::pair{"t", t[i]}, std::pair{"reference", ref[i]}, std::pair{"output", out[i]}}) {
      if (!std::isfinite(v)) {
        return InvalidArgumentError(
            fmt::format("{} is not finite at row {} (0-based): {}", name, i, v));
      }
    }
    if (i > 0 && !(t[i] > t[i - 1])) {
      return InvalidArgumentError(fmt::format(
          "t is not strictly increasing at row {} (0-based): {} after {}", i, t[i], t[i - 1]));
    }
  }
  return Status::Ok();
}

// Samples covering the largest whole number of periods of f from the record start: with
// mean interval Δt, K = ⌊f·N·Δt⌋ periods take round(K/(f·Δt)) samples.
std::size_t WholePeriodSamples(SampleView t, double f_hz) {
  const std::size_t n = t.size();
  if (n < 2) return n;
  const double dt = (t[n - 1] - t[0]) / static_cast<double>(n - 1);
  const double periods = f_hz * dt * static_cast<double>(n);
  const double whole = std::floor(periods * (1 + 1e-12));
  if (whole < 1) return n;  // the fit reports "too few periods"
  const double keep = std::round(whole / (f_hz * dt));
  return std::min(n, static_cast<std::size_t>(keep));
}

std::string ConvertedUnit(int k) {
  switch (k) {
    case 0:
      return "reference unit";
    case 1:
      return "reference unit/s";
    case 2:
      return "reference unit/s^2";
    case -1:
      return "reference unit*s";
    default:
      return "reference unit*s^2";
  }
}

double SnrDb(const SineFit& f) {
  return 20 * std::log10(f.amplitude / (std::sqrt(2.0) * f.residual_std));
}

}  // namespace

const char* MotionQuantityName(MotionQuantity q) {
  switch (q) {
    case MotionQuantity::kAngle:
      return "angle";
    case MotionQuantity::kRate:
      return "rate";
    case MotionQuantity::kAcceleration:
      return "acceleration";
  }
  return "?";
}

Result<MotionQuantity> ParseMotionQuantity(std::string_view name) {
  for (MotionQuantity q :
       {MotionQuantity::kAngle, MotionQuantity::kRate, MotionQuantity::kAcceleration}) {
    if (name == MotionQuantityName(q)) return q;
  }
  return InvalidArgumentError(
      fmt::format("unknown quantity '{}' (expected angle, rate or acceleration)", name));
}

Status SineResponseOptions::Validate() const {
  GYROCAL_RETURN_IF_ERROR(fit.Validate());
  for (const auto& [name, v] :
       {std::pair{"reference_amplitude_rel_uncertainty", reference_amplitude_rel_uncertainty},
        std::pair{"reference_phase_uncertainty_deg", reference_phase_uncertainty_deg},
        std::pair{"timing_skew_uncertainty_s", timing_skew_uncertainty_s},
        std::pair{"reference_resolution", reference_resolution},
        std::pair{"output_resolution", output_resolution},
        std::pair{"warn_below_periods", warn_below_periods}}) {
    if (!std::isfinite(v) || v < 0) {
      return InvalidArgumentError(fmt::format("{} must be finite and >= 0, got {}", name, v));
    }
  }
  if (!std::isfinite(min_snr_db)) return InvalidArgumentError("min_snr_db must be finite");
  return Status::Ok();
}

Result<SineResponseResult> AnalyzeSineResponse(SampleView t_s, SampleView reference,
                                               SampleView output, double frequency_hz,
                                               const SineResponseOptions& options) {
  GYROCAL_RETURN_IF_ERROR(options.Validate().WithContext("SineResponseOptions"));
  GYROCAL_RETURN_IF_ERROR(ValidateChannels(t_s, reference, output));
  if (!std::isfinite(frequency_hz) || !(frequency_hz > 0)) {
    return InvalidArgumentError(
        fmt::format("frequency must be positive and finite, got {} Hz", frequency_hz));
  }
  SineResponseResult res;
  res.effective_options = options;
  res.frequency_hz = frequency_hz;
  res.samples_total = t_s.size();
  const std::size_t n =
      options.trim_to_whole_periods ? WholePeriodSamples(t_s, frequency_hz) : t_s.size();
  const SampleView t = t_s.subview(0, n), ref = reference.subview(0, n), out = output.subview(0, n);
  res.samples_used = n;

  Result<SineFit> rf = FitSineKnownFrequency(t, ref, frequency_hz, options.fit);
  if (!rf.ok()) return rf.status().WithContext("reference channel");
  Result<SineFit> of = options.dut_free_frequency
                           ? FitSineFreeFrequency(t, out, frequency_hz, options.fit)
                           : FitSineKnownFrequency(t, out, frequency_hz, options.fit);
  if (!of.ok()) return of.status().WithContext("DUT output channel");
  res.reference_fit = std::move(*rf);
  res.output_fit = std::move(*of);
  const SineFit& r = res.reference_fit;
  const SineFit& o = res.output_fit;
  res.periods_used = r.periods;
  // "No sine": not above 3σ of its own estimate, or at the rounding level of the signal.
  const double level = std::abs(r.offset) + r.amplitude + std::abs(r.drift_per_s) * r.duration_s;
  if (!(r.amplitude > 3 * r.amplitude_uncertainty) || !(r.amplitude > 1e-12 * level)) {
    return InvalidArgumentError(fmt::format(
        "the reference channel has zero sine amplitude at {} Hz (fitted {:.3g} ± {:.2g}): wrong "
        "--frequency or a dead channel?",
        frequency_hz, r.amplitude, r.amplitude_uncertainty));
  }

  const int k =
      static_cast<int>(options.dut_quantity) - static_cast<int>(options.reference_quantity);
  const double omega = kTwoPi * frequency_hz;
  const double factor = std::pow(omega, k);
  res.conversion_order = k;
  res.reference_amplitude = r.amplitude * factor;
  res.reference_phase_deg = WrapDeg(r.phase_deg + 90.0 * k);
  res.output_amplitude = o.amplitude;
  res.output_phase_deg = o.phase_deg;
  res.sensitivity = o.amplitude / res.reference_amplitude;
  res.phase_lag_deg = WrapDeg(res.reference_phase_deg - o.phase_deg);
  res.residual_rms = o.residual_rms;
  res.reference_residual_rms = r.residual_rms;
  res.reference_snr_db = SnrDb(r);
  res.output_snr_db = SnrDb(o);
  res.dut_frequency_hz = o.frequency_hz;
  res.dut_frequency_uncertainty_hz = o.frequency_uncertainty_hz;
  if (options.dut_free_frequency) {
    res.dut_clock_offset_ppm = (o.frequency_hz / frequency_hz - 1) * 1e6;
  }

  // Budgets. Resolution q as white noise q/√12 seen through the sine-fit bound √(2/N).
  const double bound = std::sqrt(2.0 / static_cast<double>(n)) / std::sqrt(12.0);
  const std::string ref_unit = "reference unit";
  const double s = res.sensitivity;
  UncertaintyBudget& bs = res.sensitivity_budget;
  bs = UncertaintyBudget("sensitivity", "output unit/" + ConvertedUnit(k), s);
  bs.Add("DUT output fit covariance", UncertaintyKind::kTypeA, o.amplitude_uncertainty,
         "output unit", 1 / res.reference_amplitude, o.dof);
  bs.Add("reference fit covariance", UncertaintyKind::kTypeA, r.amplitude_uncertainty, ref_unit,
         -s / r.amplitude, r.dof);
  bs.AddRelative("reference standard (amplitude)", UncertaintyKind::kTypeB,
                 options.reference_amplitude_rel_uncertainty);
  bs.Add("output resolution", UncertaintyKind::kTypeB, bound * options.output_resolution,
         "output unit", 1 / res.reference_amplitude);
  bs.Add("reference resolution", UncertaintyKind::kTypeB, bound * options.reference_resolution,
         ref_unit, -s / r.amplitude);
  UncertaintyBudget& bp = res.phase_lag_budget;
  bp = UncertaintyBudget("phase_lag", "deg", res.phase_lag_deg);
  bp.Add("reference fit covariance", UncertaintyKind::kTypeA, r.phase_uncertainty_deg, "deg", 1,
         r.dof);
  bp.Add("DUT output fit covariance", UncertaintyKind::kTypeA, o.phase_uncertainty_deg, "deg", -1,
         o.dof);
  bp.Add("reference standard (phase)", UncertaintyKind::kTypeB,
         options.reference_phase_uncertainty_deg, "deg", 1);
  bp.Add("timing skew", UncertaintyKind::kTypeB, options.timing_skew_uncertainty_s, "s",
         360.0 * frequency_hz);
  bp.Add("output resolution", UncertaintyKind::kTypeB,
         bound * options.output_resolution / o.amplitude * kRadToDeg, "deg", -1);
  bp.Add("reference resolution", UncertaintyKind::kTypeB,
         bound * options.reference_resolution / r.amplitude * kRadToDeg, "deg", 1);
  res.sensitivity_uncertainty = bs.combined_standard_uncertainty();
  res.phase_lag_uncertainty_deg = bp.combined_standard_uncertainty();

  std::vector<std::string>& w = res.warnings;
  for (const std::string& m : r.warnings) w.push_back("reference fit: " + m);
  for (const std::string& m : o.warnings) w.push_back("DUT output fit: " + m);
  if (res.periods_used < options.warn_below_periods) {
    w.push_back(fmt::format(
        "only {:.3g} periods are used: drift and harmonics bias short records more; record at "
        "least {:g} periods",
        res.periods_used, options.warn_below_periods));
  }
  for (const auto& [name, snr] :
       {std::pair{"reference", res.reference_snr_db}, std::pair{"DUT output", res.output_snr_db}}) {
    if (snr < options.min_snr_db) {
      w.push_back(fmt::format(
          "the {} channel's SNR is {:.1f} dB (< {:g} dB): the fit is noise-dominated; raise the "
          "excitation or average longer",
          name, snr, options.min_snr_db));
    }
  }
  if (options.dut_free_frequency) {
    if (std::abs(t[0]) > 2 * (t[n - 1] - t[0]) / static_cast<double>(n - 1)) {
      w.push_back(fmt::format(
          "the record starts at t = {} s: the DUT phase is extrapolated to t = 0 with its own "
          "fitted frequency; t = 0 should be the instant the DUT clock is synchronised",
          t[0]));
    }
    if (std::abs(*res.dut_clock_offset_ppm) > 1000) {
      w.push_back(
          fmt::format("the DUT frequency is {:.1f} ppm off the nominal frequency: is "
                      "--frequency right?",
                      *res.dut_clock_offset_ppm));
    }
  }
  return res;
}

}  // namespace gyrocal::analysis
