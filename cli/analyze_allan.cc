// gyrocal analyze allan: file → column → phase record → AnalyzeAllan → JSON or a table.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/allan.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/common/executor.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::cli {

namespace {

using analysis::AllanOptions;
using analysis::AllanResult;
using analysis::PhaseRecord;

const char* NoiseName(int alpha) {
  switch (alpha) {
    case 2:
      return "white PM (quantization)";
    case 1:
      return "flicker PM";
    case 0:
      return "white FM (ARW)";
    case -1:
      return "flicker FM (bias inst.)";
    case -2:
      return "random-walk FM (RRW)";
  }
  return "?";
}

// The phase record views the column where it lies (a .npy mapping or a parsed CSV
// column): nothing as large as the record is copied or allocated.
// Errors from the file itself already name it; errors about the samples get `source`.
Result<PhaseRecord> LoadPhase(io::DataFile& file, std::size_t column, const std::string& source,
                              Executor* executor) {
  GYROCAL_ASSIGN_OR_RETURN(SampleView view, file.Column(column));
  Result<PhaseRecord> phase = PhaseRecord::FromRates(view, executor);
  if (!phase.ok()) return phase.status().WithContext(source);
  return phase;
}

void PrintTable(const AllanResult& r, const std::string& source) {
  const std::string unit(analysis::RateUnitSymbol(r.effective_options.unit));
  std::printf("Allan deviation of %s\n", source.c_str());
  std::printf("  %lld samples at %g Hz (%.6g s), mean %.6g %s, taus %s\n",
              static_cast<long long>(r.n_samples), r.sample_rate_hz,
              static_cast<double>(r.n_samples) / r.sample_rate_hz, r.mean, unit.c_str(),
              r.effective_options.taus.ToString().c_str());
  const double conf = r.effective_options.confidence * 100;
  std::printf("\n  %12s %11s %13s %13s %13s %9s  %s\n", "tau [s]", "m",
              fmt::format("ADEV [{}]", unit).c_str(), fmt::format("lo {:.1f}%", conf).c_str(),
              fmt::format("hi {:.1f}%", conf).c_str(), "edf", "noise type (EDF)");
  for (const analysis::AllanPoint& p : r.points) {
    std::printf("  %12.6g %11lld %13.6e %13.6e %13.6e %9.4g  %s%s\n", p.tau_s,
                static_cast<long long>(p.m), p.adev, p.adev_lo, p.adev_hi, p.edf,
                NoiseName(p.noise_alpha), p.noise_alpha_measured ? "" : " (assumed)");
  }
  if (r.effective_options.modified || r.effective_options.hadamard) {
    std::printf("\n  %12s %13s %13s\n", "tau [s]", "MDEV", "OHDEV");
    for (const analysis::AllanPoint& p : r.points) {
      std::printf("  %12.6g %13s %13s\n", p.tau_s,
                  p.mdev ? fmt::format("{:.6e}", *p.mdev).c_str() : "-",
                  p.hdev ? fmt::format("{:.6e}", *p.hdev).c_str() : "-");
    }
  }
  if (!r.noise.empty()) {
    std::printf(
        "\nNoise terms (IEEE Std 952 model fitted to the whole curve; ± standard "
        "uncertainty)\n");
    for (const analysis::NoiseTermReport& t : r.noise) {
      std::string what;
      if (t.resolved) {
        what = fmt::format("{:.4g} ± {:.2g} {}", t.value, t.uncertainty, t.unit);
        if (std::isfinite(t.dominant_tau_min_s)) {
          what += fmt::format("   dominates tau {:.3g}–{:.3g} s", t.dominant_tau_min_s,
                              t.dominant_tau_max_s);
        }
      } else if (std::isfinite(t.upper_limit)) {
        what = fmt::format("not resolved (below about {:.2g} {})", t.upper_limit, t.unit);
      } else {
        what = "not resolved";
      }
      std::printf("  %-18s %s\n", std::string(analysis::NoiseTermKey(t.term)).c_str(),
                  what.c_str());
    }
    for (const analysis::NoiseTermReport& t : r.noise) {
      if (t.resolved && std::isfinite(t.per_sample_sigma)) {
        std::printf("  %s per sample at %g Hz: %.4g %s (discrete sigma, not a density)\n",
                    std::string(analysis::NoiseTermKey(t.term)).c_str(), r.sample_rate_hz,
                    t.per_sample_sigma, unit.c_str());
      }
    }
  }
  for (const std::string& w : r.warnings) std::printf("note: %s\n", w.c_str());
}

Status Run(const GlobalArgs& g, const AnalyzeAllanArgs& a) {
  AllanOptions opt;
  opt.sample_rate_hz = a.rate_hz;
  if (!(a.rate_hz > 0) || !std::isfinite(a.rate_hz)) {
    return InvalidArgumentError(
        fmt::format("--rate must be a sample rate > 0 Hz, got {}", a.rate_hz));
  }
  GYROCAL_ASSIGN_OR_RETURN(opt.taus, analysis::TauSpec::Parse(a.taus));
  GYROCAL_ASSIGN_OR_RETURN(opt.unit, analysis::ParseRateUnit(a.units));
  opt.confidence = a.confidence;
  opt.modified = a.modified;
  opt.hadamard = a.hadamard;
  opt.fit_noise = !a.no_fit;
  GYROCAL_RETURN_IF_ERROR(opt.Validate().WithContext("options"));

  const auto t0 = std::chrono::steady_clock::now();
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  std::size_t column = 0;
  if (a.column.empty()) {
    GYROCAL_ASSIGN_OR_RETURN(column, file.SingleColumn());
  } else {
    GYROCAL_ASSIGN_OR_RETURN(column, file.ResolveColumn(a.column));
  }
  const std::string source = fmt::format("{} column {}", a.input, file.column_names()[column]);

  ThreadPool pool(g.threads);
  opt.executor = &pool;
  GYROCAL_ASSIGN_OR_RETURN(PhaseRecord phase, LoadPhase(file, column, source, &pool));
  Result<AllanResult> result = analysis::AnalyzeAllan(phase, opt);
  if (!result.ok()) return result.status().WithContext(source);
  spdlog::info("allan done input={} samples={} taus={} seconds={:.3f}", a.input, result->n_samples,
               result->points.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());

  if (a.json) {
    PrintResultJson(analysis::AllanResultToJson(*result),
                    {{"path", a.input}, {"column", file.column_names()[column]}});
  } else {
    PrintTable(*result, source);
  }
  return Status();
}

}  // namespace

int RunAnalyzeAllan(const GlobalArgs& g, const AnalyzeAllanArgs& a) { return ExitCode(Run(g, a)); }

}  // namespace gyrocal::cli
