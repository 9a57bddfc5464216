// gyrocal analyze shock: t + reference angle (or raw quadrature ux, uy) + DUT output →
// per-pulse width, peaks, peak-ratio sensitivity and LS-shift delay → JSON or a table.
#include <fmt/format.h>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/analysis/shock.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::cli {

namespace {

using analysis::ShockOptions;
using analysis::ShockQuantity;
using analysis::ShockResult;

// Columns by name (CSV) or by position (.npy): t, angle, output or t, ux, uy, output.
Result<std::vector<std::vector<double>>> ReadColumns(io::DataFile& file,
                                                     const std::vector<std::string>& names) {
  std::vector<std::size_t> idx(names.size());
  if (file.has_named_columns()) {
    std::string missing;
    for (std::size_t k = 0; k < names.size(); ++k) {
      Result<std::size_t> c = file.ResolveColumn(names[k]);
      if (!c.ok() || file.column_names()[*c] != names[k]) {
        missing += (missing.empty() ? "" : ", ") + names[k];
      } else {
        idx[k] = *c;
      }
    }
    if (!missing.empty()) {
      std::string have;
      for (const std::string& n : file.column_names()) have += (have.empty() ? "" : ", ") + n;
      std::string want;
      for (const std::string& n : names) want += (want.empty() ? "" : ",") + n;
      return InvalidArgumentError(fmt::format("{} needs columns {} (missing {}); it has: {}",
                                              file.path(), want, missing, have));
    }
  } else {
    if (file.columns() != names.size()) {
      std::string want;
      for (const std::string& n : names) want += (want.empty() ? "" : ", ") + n;
      return InvalidArgumentError(fmt::format("{} needs {} columns ({}); it has {}", file.path(),
                                              names.size(), want, file.columns()));
    }
    for (std::size_t k = 0; k < names.size(); ++k) idx[k] = k;
  }
  std::vector<std::vector<double>> cols(names.size(), std::vector<double>(file.rows()));
  for (std::size_t k = 0; k < names.size(); ++k) {
    GYROCAL_RETURN_IF_ERROR(file.CopyColumn(idx[k], cols[k]));
  }
  return cols;
}

void PrintTable(const ShockResult& r, const std::string& path) {
  const char* unit = analysis::ShockQuantityUnit(r.effective_options.dut_quantity);
  std::printf("Angular shock of %s (%zu samples at %g Hz, DUT senses %s)\n", path.c_str(),
              r.n_samples, r.sample_rate_hz,
              analysis::ShockQuantityName(r.effective_options.dut_quantity));
  if (r.quadrature) {
    const analysis::QuadratureFit& q = *r.quadrature;
    std::printf(
        "  quadrature: offsets %.4g, %.4g  ratio %.6g  error %.4g deg  residual %.3g  "
        "(%.4g periods, pitch %g deg)\n",
        q.params.offset_x, q.params.offset_y, q.params.amplitude_ratio,
        q.params.quadrature_error_rad * 57.29577951308232, q.radius_residual_rms, q.arc_periods,
        r.grating_pitch_deg);
  }
  std::printf("\n  %3s %10s %11s %12s %14s %14s %14s %12s\n", "#", "start [s]", "width [ms]",
              "f_c [Hz]", ("ref [" + std::string(unit) + "]").c_str(), "output", "sensitivity",
              "delay [us]");
  for (std::size_t i = 0; i < r.pulses.size(); ++i) {
    const analysis::ShockPulse& p = r.pulses[i];
    std::printf("  %3zu %10.6f %11.5f %12.5g %14.7g %14.7g %14.8g %12.4f\n", i + 1, p.start_s,
                p.width_s * 1e3, p.cutoff_hz, p.peak_reference, p.peak_output, p.sensitivity,
                p.delay_s * 1e6);
    std::printf("  %3s %10s %11.2g %12s %14.2g %14.2g %14.2g %12.3g  (standard uncertainties)\n",
                "", "", p.width_s_uncertainty * 1e3, "", p.peak_reference_uncertainty,
                p.peak_output_uncertainty, p.sensitivity_uncertainty, p.delay_s_uncertainty * 1e6);
  }
  std::printf("\n  per width: %10s %4s %16s %12s %12s %10s\n", "width [ms]", "n", "sensitivity",
              "std", "delay [us]", "std [us]");
  for (const analysis::ShockWidthGroup& g : r.widths) {
    std::printf("  %21.5f %4zu %16.8g %12.3g %12.4f %10.3g\n", g.width_s * 1e3, g.n_pulses,
                g.sensitivity_mean, g.sensitivity_std, g.delay_mean_s * 1e6, g.delay_std_s * 1e6);
  }
  for (const std::string& w : r.warnings) std::printf("note: %s\n", w.c_str());
}

Status Run(const AnalyzeShockArgs& a) {
  ShockOptions opt;
  opt.dut_quantity = a.dut == "angle"          ? ShockQuantity::kAngle
                     : a.dut == "acceleration" ? ShockQuantity::kAcceleration
                                               : ShockQuantity::kRate;
  opt.cutoff_factor = a.cutoff_factor;
  opt.min_width_s = a.min_width_s;
  opt.differentiator = a.differentiator == "dft" ? analysis::Differentiator::kDft
                                                 : analysis::Differentiator::kCentralDifference;
  GYROCAL_RETURN_IF_ERROR(opt.Validate());
  const bool quadrature = a.reference == "quadrature";
  if (quadrature && !(a.grating_pitch_deg > 0)) {
    return InvalidArgumentError("--reference quadrature needs --grating-pitch-deg G (> 0)");
  }
  if (!quadrature && a.grating_pitch_deg != 0) {
    return InvalidArgumentError("--grating-pitch-deg applies only to --reference quadrature");
  }
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  const std::vector<std::string> names = quadrature
                                             ? std::vector<std::string>{"t", "ux", "uy", "output"}
                                             : std::vector<std::string>{"t", "angle", "output"};
  GYROCAL_ASSIGN_OR_RETURN(std::vector<std::vector<double>> c, ReadColumns(file, names));
  Result<ShockResult> r = quadrature ? analysis::AnalyzeShockQuadrature(c[0], c[1], c[2], c[3],
                                                                        a.grating_pitch_deg, opt)
                                     : analysis::AnalyzeShock(c[0], c[1], c[2], opt);
  if (!r.ok()) return r.status().WithContext(a.input);
  if (a.json) {
    PrintResultJson(analysis::ShockResultToJson(*r),
                    {{"path", a.input}, {"reference", a.reference}});
  } else {
    PrintTable(*r, a.input);
  }
  return Status();
}

}  // namespace

int RunAnalyzeShock(const GlobalArgs&, const AnalyzeShockArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
