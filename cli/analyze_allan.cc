// gyrocal analyze allan: file (CSV, .npy or a step blob of the store) → column → phase record
// → AnalyzeAllan → JSON or a table.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string_view>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/allan.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/common/executor.h"
#include "gyrocal/io/data_file.h"
#include "gyrocal/io/mapped_file.h"
#include "gyrocal/server/step_codec.h"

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

// True when `path` starts with a step blob's magic (docs/storage.md, "Step data blobs"): a
// blob file of the store, e.g. DATA/blobs/ab/cd/<hash>. False for anything else, a missing
// file included (DataFile::Open then says what is wrong).
bool IsStepBlob(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  char head[8];
  const bool magic = std::fread(head, 1, sizeof head, f) == sizeof head &&
                     std::string_view(head, sizeof head) == server::kStepBlobMagic;
  std::fclose(f);
  return magic;
}

// A record to analyse: the samples viewed where they lie, with what they came from.
struct Record {
  SampleView view;
  std::string column;                   // its name, for the JSON's input.column
  double rate_hz = 0;                   // a step blob's own rate (1 / dt_s); 0 for CSV and .npy
  std::optional<io::DataFile> file;     // CSV or .npy
  std::shared_ptr<const void> mapping;  // a step blob's mapped file
};

// A step blob is read in place as the server reads it (ViewStepData over the mapped file):
// the column is a strided view of the mapping, and nothing as large as the record is copied.
Result<Record> OpenStepBlob(const std::string& path, const std::string& column) {
  GYROCAL_ASSIGN_OR_RETURN(io::MappedFile m, io::MappedFile::Open(path));
  auto mapping = std::make_shared<const io::MappedFile>(std::move(m));
  Result<server::StepData> step = server::ViewStepData(mapping->bytes(), mapping);
  if (!step.ok()) {
    // A malformed input file is the caller's to fix, as a malformed .npy is (exit 2).
    if (step.status().code() == StatusCode::kDataLoss) {
      return InvalidArgumentError(path + ": " + step.status().message());
    }
    return step.status().WithContext(path);
  }
  const hardware::Window& w = step->window;
  std::size_t c = 0;
  if (column.empty()) {
    if (w.channels.size() != 1) {
      return InvalidArgumentError(
          fmt::format("{} holds {} channels: pick one with --column", path, w.channels.size()));
    }
  } else if (Result<std::size_t> named = w.Find(column); named.ok()) {
    c = *named;
  } else {
    std::size_t index = 0;
    const auto [end, ec] = std::from_chars(column.data(), column.data() + column.size(), index);
    if (ec != std::errc() || end != column.data() + column.size() || index >= w.channels.size()) {
      return NotFoundError(path + ": " + named.status().message());
    }
    c = index;
  }
  Record r;
  r.view = w.column(c);
  r.column = w.channels[c].name;
  r.rate_hz = 1.0 / w.dt_s;
  r.mapping = std::move(step->window.keep);  // keeps the view's bytes
  return r;
}

Result<Record> OpenRecord(const AnalyzeAllanArgs& a) {
  if (IsStepBlob(a.input)) return OpenStepBlob(a.input, a.column);
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  std::size_t column = 0;
  if (a.column.empty()) {
    GYROCAL_ASSIGN_OR_RETURN(column, file.SingleColumn());
  } else {
    GYROCAL_ASSIGN_OR_RETURN(column, file.ResolveColumn(a.column));
  }
  Record r;
  r.column = file.column_names()[column];
  r.file.emplace(std::move(file));
  GYROCAL_ASSIGN_OR_RETURN(r.view, r.file->Column(column));
  return r;
}

Status Run(const GlobalArgs& g, const AnalyzeAllanArgs& a) {
  AllanOptions opt;
  opt.sample_rate_hz = a.rate_hz;
  const bool step_blob = IsStepBlob(a.input);
  if (!a.rate_given && !step_blob) {
    return InvalidArgumentError(
        "--rate is required for a CSV or .npy record (a step blob of the store carries its own)");
  }
  if (a.rate_given && (!(a.rate_hz > 0) || !std::isfinite(a.rate_hz))) {
    return InvalidArgumentError(
        fmt::format("--rate must be a sample rate > 0 Hz, got {}", a.rate_hz));
  }
  GYROCAL_ASSIGN_OR_RETURN(opt.taus, analysis::TauSpec::Parse(a.taus));
  GYROCAL_ASSIGN_OR_RETURN(opt.unit, analysis::ParseRateUnit(a.units));
  opt.confidence = a.confidence;
  opt.modified = a.modified;
  opt.hadamard = a.hadamard;
  opt.fit_noise = !a.no_fit;
  if (a.rate_given) GYROCAL_RETURN_IF_ERROR(opt.Validate().WithContext("options"));

  const auto t0 = std::chrono::steady_clock::now();
  GYROCAL_ASSIGN_OR_RETURN(Record record, OpenRecord(a));
  if (!a.rate_given) {
    // The station's rate exactly as the server's analysis takes it (1 / dt_s).
    opt.sample_rate_hz = record.rate_hz;
    GYROCAL_RETURN_IF_ERROR(opt.Validate().WithContext("options"));
  }
  const std::string source = fmt::format("{} column {}", a.input, record.column);

  ThreadPool pool(g.threads);
  opt.executor = &pool;
  Result<PhaseRecord> phase = PhaseRecord::FromRates(record.view, &pool);
  if (!phase.ok()) return phase.status().WithContext(source);
  Result<AllanResult> result = analysis::AnalyzeAllan(*phase, opt);
  if (!result.ok()) return result.status().WithContext(source);
  spdlog::info("allan done input={} samples={} taus={} seconds={:.3f}", a.input, result->n_samples,
               result->points.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());

  if (a.json) {
    PrintResultJson(analysis::AllanResultToJson(*result),
                    {{"path", a.input}, {"column", record.column}});
  } else {
    PrintTable(*result, source);
  }
  return Status();
}

}  // namespace

int RunAnalyzeAllan(const GlobalArgs& g, const AnalyzeAllanArgs& a) { return ExitCode(Run(g, a)); }

}  // namespace gyrocal::cli
