// gyrocal analyze rate: step means (rate_dps, output) → scale factor, nonlinearity,
// asymmetry → JSON or a table.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <string_view>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/rate_scale_factor.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::cli {

namespace {

using analysis::RateScaleFactorOptions;
using analysis::RateScaleFactorResult;
using analysis::RateStep;

Status ParsePolyTerms(std::string_view text, RateScaleFactorOptions* opt) {
  opt->poly_abs = opt->poly_square = opt->poly_cube = false;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view t = text.substr(0, comma);
    if (t == "abs") {
      opt->poly_abs = true;
    } else if (t == "square") {
      opt->poly_square = true;
    } else if (t == "cube") {
      opt->poly_cube = true;
    } else {
      return InvalidArgumentError(
          fmt::format("--poly-terms: unknown term '{}' (expected any of abs, square, cube)", t));
    }
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return Status();
}

// The steps: CSV columns "rate_dps" and "output" by name; .npy: columns 0 and 1.
Result<std::vector<RateStep>> ReadSteps(io::DataFile& file) {
  std::size_t c_rate = 0, c_out = 1;
  if (file.has_named_columns()) {
    Result<std::size_t> r = file.ResolveColumn("rate_dps");
    Result<std::size_t> o = file.ResolveColumn("output");
    if (!r.ok() || !o.ok() || file.column_names()[*r] != "rate_dps" ||
        file.column_names()[*o] != "output") {
      std::string cols;
      for (const std::string& n : file.column_names()) cols += (cols.empty() ? "" : ", ") + n;
      return InvalidArgumentError(
          fmt::format("{} needs columns named rate_dps and output; it has: {}", file.path(), cols));
    }
    c_rate = *r;
    c_out = *o;
  } else if (file.columns() != 2) {
    return InvalidArgumentError(fmt::format("{} needs two columns (rate_dps, output); it has {}",
                                            file.path(), file.columns()));
  }
  GYROCAL_ASSIGN_OR_RETURN(SampleView rate, file.Column(c_rate));
  GYROCAL_ASSIGN_OR_RETURN(SampleView out, file.Column(c_out));
  std::vector<RateStep> steps(file.rows());
  for (std::size_t i = 0; i < steps.size(); ++i) steps[i] = {rate[i], out[i]};
  return steps;
}

std::string Opt(const std::optional<double>& v, const char* fmt_spec = "{:.6g}") {
  return v ? fmt::format(fmt::runtime(fmt_spec), *v) : std::string("-");
}

void PrintTable(const RateScaleFactorResult& r, const std::string& path) {
  std::printf("Rate scale factor of %s (%zu steps, full scale %g deg/s)\n", path.c_str(),
              r.steps.size(), r.full_scale_rate_dps);
  std::printf("  scale factor K   %.9g ± %.2g output/(deg/s)\n", r.scale_factor,
              r.scale_factor_uncertainty);
  std::printf("  bias B           %.6g ± %.2g output\n", r.bias, r.bias_uncertainty);
  std::printf("  nonlinearity     %.4g ppm of full-scale output (max residual)\n",
              r.nonlinearity_ppm);
  std::printf("  asymmetry        %s ± %s ppm (K+ %s, K- %s; joint fit)\n",
              Opt(r.asymmetry_ppm, "{:.4g}").c_str(),
              Opt(r.asymmetry_uncertainty_ppm, "{:.2g}").c_str(),
              Opt(r.scale_factor_positive, "{:.9g}").c_str(),
              Opt(r.scale_factor_negative, "{:.9g}").c_str());
  std::printf("  residual rms     %.4g output (%d dof)\n", r.residual_rms, r.dof);
  std::printf("\n  %12s %16s %16s %14s\n", "rate [deg/s]", "output", "sensitivity", "residual");
  for (const analysis::RateStepReport& s : r.steps) {
    std::printf("  %12g %16.9g %16s %14.4g\n", s.rate_dps, s.output,
                Opt(s.sensitivity, "{:.9g}").c_str(), s.residual);
  }
  if (!r.per_rate_asymmetry_pct.empty()) {
    std::printf("\n  per-rate asymmetry |S'(+w) - S'(-w)| / mean, S' = (U - b)/w\n");
    for (const analysis::PerRateAsymmetry& a : r.per_rate_asymmetry_pct) {
      std::printf("  %12g deg/s %12.4g %%\n", a.rate_dps, a.value);
    }
  }
  if (!r.repeatability.empty()) {
    std::printf("\n  repeatability (rates with repeated steps)\n");
    for (const analysis::RateRepeatability& x : r.repeatability) {
      std::printf("  %12g deg/s  n=%d  output std %.4g  sensitivity std %s ppm\n", x.rate_dps,
                  x.repeats, x.output_std, Opt(x.sensitivity_std_ppm, "{:.4g}").c_str());
    }
  }
  if (r.polynomial) {
    std::printf("\n  polynomial model (residual rms %.4g, %d dof)\n", r.polynomial->residual_rms,
                r.polynomial->dof);
    for (const analysis::PolynomialTerm& t : r.polynomial->terms) {
      std::printf("  %8s %16.9g ± %.2g\n", t.name.c_str(), t.value, t.uncertainty);
    }
    if (r.polynomial->asymmetry_ppm) {
      std::printf("  asymmetry 2*k_abs/k1 = %.4g ppm\n", *r.polynomial->asymmetry_ppm);
    }
  }
  for (const std::string& w : r.warnings) std::printf("note: %s\n", w.c_str());
}

Status Run(const AnalyzeRateArgs& a) {
  RateScaleFactorOptions opt;
  opt.fit_polynomial = a.polynomial;
  if (a.polynomial) GYROCAL_RETURN_IF_ERROR(ParsePolyTerms(a.poly_terms, &opt));
  GYROCAL_RETURN_IF_ERROR(opt.Validate());
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<RateStep> steps, ReadSteps(file));
  Result<RateScaleFactorResult> r = analysis::AnalyzeRateScaleFactor(steps, opt);
  if (!r.ok()) return r.status().WithContext(a.input);
  if (a.json) {
    PrintResultJson(analysis::RateScaleFactorResultToJson(*r), {{"path", a.input}});
  } else {
    PrintTable(*r, a.input);
  }
  return Status();
}

}  // namespace

int RunAnalyzeRate(const GlobalArgs&, const AnalyzeRateArgs& a) { return ExitCode(Run(a)); }

}  // namespace gyrocal::cli
