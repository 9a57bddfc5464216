// gyrocal analyze sine: one excitation frequency, columns t,reference,output → sensitivity
// and phase lag (3-parameter fits, or 4-parameter on the DUT) → JSON or a table.
#include <fmt/format.h>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/frequency_response.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::cli {

namespace {

using analysis::SineResponseOptions;
using analysis::SineResponseResult;

struct Channels {
  SampleView t, reference, output;
};

// CSV: columns "t", "reference", "output" by name; .npy: columns 0, 1, 2.
Result<Channels> ReadChannels(io::DataFile& file) {
  const std::vector<std::string> names = {"t", "reference", "output"};
  std::vector<std::size_t> cols = {0, 1, 2};
  if (file.has_named_columns()) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      Result<std::size_t> c = file.ResolveColumn(names[i]);
      if (!c.ok() || file.column_names()[*c] != names[i]) {
        std::string have;
        for (const std::string& n : file.column_names()) have += (have.empty() ? "" : ", ") + n;
        return InvalidArgumentError(fmt::format(
            "{} needs columns named t, reference and output; it has: {}", file.path(), have));
      }
      cols[i] = *c;
    }
  } else if (file.columns() != 3) {
    return InvalidArgumentError(fmt::format(
        "{} needs three columns (t, reference, output); it has {}", file.path(), file.columns()));
  }
  Channels ch;
  GYROCAL_ASSIGN_OR_RETURN(ch.t, file.Column(cols[0]));
  GYROCAL_ASSIGN_OR_RETURN(ch.reference, file.Column(cols[1]));
  GYROCAL_ASSIGN_OR_RETURN(ch.output, file.Column(cols[2]));
  return ch;
}

void PrintTable(const SineResponseResult& r, const std::string& path) {
  const SineResponseOptions& o = r.effective_options;
  std::printf("Sine response of %s at %g Hz (reference %s -> DUT %s)\n", path.c_str(),
              r.frequency_hz, analysis::MotionQuantityName(o.reference_quantity),
              analysis::MotionQuantityName(o.dut_quantity));
  std::printf("  samples used        %zu of %zu (%.6g periods%s)\n", r.samples_used,
              r.samples_total, r.periods_used, o.trim_to_whole_periods ? ", whole periods" : "");
  std::printf("  sensitivity         %.9g ± %.2g (k=1) output per converted reference unit\n",
              r.sensitivity, r.sensitivity_uncertainty);
  std::printf("  phase lag           %.6f ± %.2g deg (positive: output lags)\n", r.phase_lag_deg,
              r.phase_lag_uncertainty_deg);
  std::printf("  reference amplitude %.9g (converted, phase %.6f deg at t = 0)\n",
              r.reference_amplitude, r.reference_phase_deg);
  std::printf("  output amplitude    %.9g (phase %.6f deg at t = 0)\n", r.output_amplitude,
              r.output_phase_deg);
  std::printf("  residual rms        output %.4g, reference %.4g\n", r.residual_rms,
              r.reference_residual_rms);
  std::printf("  SNR                 output %.1f dB, reference %.1f dB\n", r.output_snr_db,
              r.reference_snr_db);
  if (r.dut_clock_offset_ppm) {
    std::printf("  DUT frequency       %.12g ± %.2g Hz (clock offset %.4f ppm)\n",
                r.dut_frequency_hz, r.dut_frequency_uncertainty_hz, *r.dut_clock_offset_ppm);
  }
  // 95 %: each budget's k is the Student-t factor of its ν_eff (docs/methods.md §10).
  std::printf("  expanded (95 %%)     sensitivity ± %.2g (k=%.3g), phase lag ± %.2g deg (k=%.3g)\n",
              r.sensitivity_budget.expanded_uncertainty(), r.sensitivity_budget.coverage_factor(),
              r.phase_lag_budget.expanded_uncertainty(), r.phase_lag_budget.coverage_factor());
  for (const std::string& w : r.warnings) std::printf("note: %s\n", w.c_str());
}

Status Run(const AnalyzeSineArgs& a) {
  SineResponseOptions opt;
  GYROCAL_ASSIGN_OR_RETURN(opt.reference_quantity, analysis::ParseMotionQuantity(a.reference));
  GYROCAL_ASSIGN_OR_RETURN(opt.dut_quantity, analysis::ParseMotionQuantity(a.dut));
  opt.dut_free_frequency = a.free_frequency;
  opt.fit.fit_drift = !a.no_drift;
  opt.trim_to_whole_periods = !a.no_trim;
  opt.reference_amplitude_rel_uncertainty = a.reference_uncertainty;
  opt.reference_phase_uncertainty_deg = a.reference_phase_uncertainty_deg;
  opt.timing_skew_uncertainty_s = a.timing_uncertainty_s;
  GYROCAL_RETURN_IF_ERROR(opt.Validate());
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  GYROCAL_ASSIGN_OR_RETURN(Channels ch, ReadChannels(file));
  Result<SineResponseResult> r =
      analysis::AnalyzeSineResponse(ch.t, ch.reference, ch.output, a.frequency_hz, opt);
  if (!r.ok()) return r.status().WithContext(a.input);
  if (a.json) {
    PrintResultJson(analysis::SineResponseResultToJson(*r), {{"path", a.input}});
  } else {
    PrintTable(*r, a.input);
  }
  return Status();
}

}  // namespace

int RunAnalyzeSine(const GlobalArgs&, const AnalyzeSineArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
