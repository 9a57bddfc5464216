// gyrocal analyze response: rows frequency_hz,sensitivity,phase_lag_deg (optionally with
// sensitivity_uncertainty,phase_lag_deg_uncertainty) → response model, DC sensitivity,
// delay, −3 dB bandwidth → JSON or a table.
#include <fmt/format.h>

#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/response_model.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::cli {

namespace {

using analysis::ResponseModelOptions;
using analysis::ResponseModelResult;
using analysis::ResponsePoint;

// CSV: columns by name, the two uncertainty columns optional (both or neither);
// .npy: 3 columns (frequency_hz, sensitivity, phase_lag_deg) or 5 (plus the uncertainties).
Result<std::vector<ResponsePoint>> ReadPoints(io::DataFile& file) {
  const std::vector<std::string> names = {"frequency_hz", "sensitivity", "phase_lag_deg",
                                          "sensitivity_uncertainty", "phase_lag_deg_uncertainty"};
  std::vector<std::size_t> cols;
  if (file.has_named_columns()) {
    for (const std::string& name : names) {
      Result<std::size_t> c = file.ResolveColumn(name);
      if (c.ok() && file.column_names()[*c] == name)
        cols.push_back(*c);
      else if (cols.size() < 3 || cols.size() == 4) {
        std::string have;
        for (const std::string& n : file.column_names()) have += (have.empty() ? "" : ", ") + n;
        return InvalidArgumentError(fmt::format(
            "{} needs columns named frequency_hz, sensitivity and phase_lag_deg (optionally "
            "sensitivity_uncertainty and phase_lag_deg_uncertainty, both); missing {}; it has: {}",
            file.path(), name, have));
      } else {
        break;  // no uncertainty columns
      }
    }
  } else if (file.columns() == 3 || file.columns() == 5) {
    for (std::size_t i = 0; i < file.columns(); ++i) cols.push_back(i);
  } else {
    return InvalidArgumentError(
        fmt::format("{} needs 3 columns (frequency_hz, sensitivity, phase_lag_deg) or 5 (plus "
                    "sensitivity_uncertainty, phase_lag_deg_uncertainty); it has {}",
                    file.path(), file.columns()));
  }
  std::vector<SampleView> v;
  for (std::size_t c : cols) {
    GYROCAL_ASSIGN_OR_RETURN(SampleView col, file.Column(c));
    v.push_back(col);
  }
  std::vector<ResponsePoint> pts(file.rows());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts[i] = {v[0][i], v[1][i], v[2][i], v.size() == 5 ? v[3][i] : 0.0,
              v.size() == 5 ? v[4][i] : 0.0};
  }
  return pts;
}

std::string Opt(const std::optional<double>& v, double u) {
  return v ? fmt::format("{:.6g} ± {:.2g} Hz", *v, u) : std::string("-");
}

void PrintTable(const ResponseModelResult& r, const std::string& path) {
  std::printf("Frequency-response model of %s (%zu points, %g to %g Hz)\n", path.c_str(),
              r.residuals.size(), r.min_frequency_hz, r.max_frequency_hz);
  std::printf("  model             %s (%s)\n", analysis::ResponseModelName(r.model),
              r.selection.c_str());
  std::printf("  dc sensitivity    %.9g ± %.2g\n", r.dc_sensitivity, r.dc_sensitivity_uncertainty);
  std::printf("  delay (group, LF) %.6g ± %.2g s\n", r.delay_s, r.delay_uncertainty_s);
  if (r.bandwidth_3db_hz) {
    std::printf("  -3 dB bandwidth   %s\n",
                Opt(r.bandwidth_3db_hz, r.bandwidth_3db_uncertainty_hz).c_str());
  } else if (r.bandwidth_lower_bound_hz) {
    std::printf("  -3 dB bandwidth   beyond the tested range: > %g Hz\n",
                *r.bandwidth_lower_bound_hz);
  } else {
    std::printf("  -3 dB bandwidth   not reported (below the tested range)\n");
  }
  std::printf("  -90 deg frequency %s\n",
              Opt(r.phase_90deg_frequency_hz, r.phase_90deg_frequency_uncertainty_hz).c_str());
  std::printf("\n  parameters\n");
  for (const analysis::ModelParameter& p : r.parameters) {
    std::printf("  %22s %16.9g ± %.2g %s\n", p.name.c_str(), p.value, p.uncertainty,
                p.unit.c_str());
  }
  std::printf("\n  candidates\n");
  for (const analysis::ResponseModelFit& f : r.candidates) {
    std::printf("  %16s chi2/dof %.4g (dof %d)  AIC %.4g  rms %.3g rel, %.3g deg%s\n",
                analysis::ResponseModelName(f.kind), f.reduced_chi2, f.dof, f.aic,
                f.magnitude_residual_rms, f.phase_residual_rms_deg,
                f.converged ? "" : "  (not converged)");
  }
  std::printf("\n  %12s %14s %14s %14s\n", "f [Hz]", "model |H|", "mag resid", "phase resid");
  for (const analysis::ResponseResidual& x : r.residuals) {
    std::printf("  %12g %14.9g %14.3g %12.4g deg\n", x.frequency_hz, x.model_sensitivity,
                x.magnitude_rel, x.phase_deg);
  }
  for (const std::string& w : r.warnings) std::printf("note: %s\n", w.c_str());
}

Status Run(const AnalyzeResponseArgs& a) {
  ResponseModelOptions opt;
  if (a.model != "auto") {
    GYROCAL_ASSIGN_OR_RETURN(opt.model, analysis::ParseResponseModel(a.model));
  }
  GYROCAL_RETURN_IF_ERROR(opt.Validate());
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<ResponsePoint> pts, ReadPoints(file));
  Result<ResponseModelResult> r = analysis::FitResponseModel(pts, opt);
  if (!r.ok()) return r.status().WithContext(a.input);
  if (a.json) {
    PrintResultJson(analysis::ResponseModelResultToJson(*r), {{"path", a.input}});
  } else {
    PrintTable(*r, a.input);
  }
  return Status();
}

}  // namespace

int RunAnalyzeResponse(const GlobalArgs&, const AnalyzeResponseArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
