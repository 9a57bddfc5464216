// gyrocal analyze multiposition: one row of mean outputs per position → accelerometer and
// gyro calibration (sensor model and compensation) → JSON or a table.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/json_output.h"
#include "gyrocal/analysis/multiposition.h"
#include "gyrocal/analysis/result_json.h"
#include "gyrocal/io/data_file.h"

namespace gyrocal::cli {

namespace {

using analysis::MultipositionOptions;
using analysis::MultipositionResult;
using analysis::PositionMeans;

constexpr const char* kColumns[] = {"position", "ax_mps2", "ay_mps2", "az_mps2",
                                    "gx_dph",   "gy_dph",  "gz_dph"};
constexpr std::size_t kNumColumns = 7;

std::string ColumnList(const io::DataFile& file) {
  std::string cols;
  for (const std::string& n : file.column_names()) cols += (cols.empty() ? "" : ", ") + n;
  return cols;
}

// CSV: the seven columns by name (others ignored); .npy: exactly seven columns in order.
Result<std::vector<PositionMeans>> ReadPositions(io::DataFile& file) {
  std::size_t idx[kNumColumns];
  if (file.has_named_columns()) {
    std::string missing;
    for (std::size_t c = 0; c < kNumColumns; ++c) {
      Result<std::size_t> r = file.ResolveColumn(kColumns[c]);
      if (!r.ok() || file.column_names()[*r] != kColumns[c]) {
        missing += (missing.empty() ? "" : ", ") + std::string(kColumns[c]);
      } else {
        idx[c] = *r;
      }
    }
    if (!missing.empty()) {
      return InvalidArgumentError(fmt::format(
          "{} lacks column(s) {}; it needs position,ax_mps2,ay_mps2,az_mps2,gx_dph,gy_dph,gz_dph "
          "and has: {}",
          file.path(), missing, ColumnList(file)));
    }
  } else {
    if (file.columns() != kNumColumns) {
      return InvalidArgumentError(fmt::format(
          "{} needs 7 columns (position, ax_mps2, ay_mps2, az_mps2, gx_dph, gy_dph, gz_dph); it "
          "has {}",
          file.path(), file.columns()));
    }
    for (std::size_t c = 0; c < kNumColumns; ++c) idx[c] = c;
  }
  std::vector<SampleView> col;
  for (std::size_t c = 0; c < kNumColumns; ++c) {
    GYROCAL_ASSIGN_OR_RETURN(SampleView v, file.Column(idx[c]));
    col.push_back(v);
  }
  std::vector<PositionMeans> out(file.rows());
  for (std::size_t r = 0; r < out.size(); ++r) {
    const double p = col[0][r];
    if (!std::isfinite(p) || p != std::round(p) || std::abs(p) > 1e6) {
      return InvalidArgumentError(
          fmt::format("{}: row {}: position {} is not a whole number", file.path(), r + 1, p));
    }
    out[r].position = static_cast<int>(p);
    for (int i = 0; i < 3; ++i) {
      out[r].f_mps2[i] = col[1 + i][r];
      out[r].omega_dph[i] = col[4 + i][r];
    }
  }
  return out;
}

std::string Pm(double v, double u, const char* f = "{:+.6g}") {
  return fmt::format(fmt::runtime(f), v) + " ± " + fmt::format("{:.2g}", u);
}

void PrintMatrix(const char* title, const analysis::Mat3& m, const analysis::Mat3& u) {
  std::printf("  %s\n", title);
  for (int i = 0; i < 3; ++i) {
    std::printf("    ");
    for (int j = 0; j < 3; ++j) std::printf(" %26s", Pm(m[i][j], u[i][j], "{:+.9f}").c_str());
    std::printf("\n");
  }
}

void PrintTable(const MultipositionResult& r, const std::string& path) {
  const MultipositionOptions& o = r.effective_options;
  std::printf(
      "Multi-position calibration of %s (%d-position, latitude %g deg, height %g m, "
      "heading %g deg)\n",
      path.c_str(), analysis::PositionCount(o.scheme), o.latitude_deg, o.height_m, o.heading_deg);
  std::printf("  gravity %.8f m/s^2 (%s, u = %.2g); Earth rate ENU [%.4f, %.4f, %.4f] deg/h\n",
              r.gravity_mps2, r.gravity_source.c_str(), r.gravity_uncertainty_mps2,
              r.earth_rate_enu_dph[0], r.earth_rate_enu_dph[1], r.earth_rate_enu_dph[2]);
  std::printf(
      "\nSensor model (truth -> output): f_meas = b_a + (I+M_a) f + K2 f^2;"
      " w_meas = b_g + (I+M_g) w + G f/g\n");
  const auto& a = r.accelerometer;
  std::printf("  accelerometer bias [m/s^2]   ");
  for (int i = 0; i < 3; ++i)
    std::printf(" %24s", Pm(a.bias_mps2[i], a.bias_mps2_uncertainty[i]).c_str());
  std::printf("\n  accelerometer K2 [1/(m/s^2)] ");
  for (int i = 0; i < 3; ++i)
    std::printf(" %24s", Pm(a.k2_per_mps2[i], a.k2_per_mps2_uncertainty[i]).c_str());
  std::printf("\n");
  PrintMatrix("accelerometer I + M_a", a.scale_misalignment, a.scale_misalignment_uncertainty);
  const auto& g = r.gyro;
  std::printf("  gyro bias [deg/h]            ");
  for (int i = 0; i < 3; ++i)
    std::printf(" %24s", Pm(g.bias_dph[i], g.bias_dph_uncertainty[i]).c_str());
  std::printf("\n");
  PrintMatrix("gyro G [deg/h per g]", g.g_sensitivity_dph_per_g,
              g.g_sensitivity_dph_per_g_uncertainty);
  if (g.scale_misalignment_estimated) {
    PrintMatrix("gyro I + M_g", g.scale_misalignment, g.scale_misalignment_uncertainty);
  } else {
    std::printf("  gyro I + M_g: not identifiable by this scheme; fixed at\n");
    for (const auto& row : g.scale_misalignment_fixed) {
      std::printf("     %12.9f %12.9f %12.9f\n", row[0], row[1], row[2]);
    }
  }
  std::printf(
      "\nCompensation (output -> truth): f = C_a (f_meas - b_a - K2 f^2); "
      "w = C_g (w_meas - b_g - G f/g)\n");
  PrintMatrix("C_a = (I + M_a)^-1", r.compensation.accel_inverse_scale_misalignment,
              r.compensation.accel_inverse_scale_misalignment_uncertainty);
  PrintMatrix("C_g = (I + M_g)^-1", r.compensation.gyro_inverse_scale_misalignment,
              r.compensation.gyro_inverse_scale_misalignment_uncertainty);
  if (!r.unidentifiable.empty()) {
    std::printf("\nNot identifiable by this scheme (directions that change no output):\n");
    for (const auto& u : r.unidentifiable) {
      std::string s;
      for (std::size_t k = 0; k < u.parameters.size(); ++k) {
        s += fmt::format("{}{:+.4g} {}", k ? " " : "", u.direction[k], u.parameters[k]);
      }
      std::printf("  %s\n", s.c_str());
    }
  }
  std::printf("\n  %3s %-15s %33s %33s\n", "pos", "orientation", "accel residual [m/s^2]",
              "gyro residual [deg/h]");
  for (const auto& p : r.residuals) {
    std::printf("  %3d %-15s %11.3g%11.3g%11.3g %11.3g%11.3g%11.3g\n", p.position,
                analysis::PositionDescription(p.position).c_str(), p.f_residual_mps2[0],
                p.f_residual_mps2[1], p.f_residual_mps2[2], p.omega_residual_dph[0],
                p.omega_residual_dph[1], p.omega_residual_dph[2]);
  }
  std::printf("\n  fit: ");
  for (const auto& f : r.fits) {
    std::printf("%s%s %s rms %.3g (%d dof)", &f == &r.fits.front() ? "" : "; ",
                f.sensor == "gyro" ? "gyro" : "acc",
                f.axis == 0   ? "x"
                : f.axis == 1 ? "y"
                              : "z",
                f.residual_rms, f.dof);
  }
  std::printf("\n");
  for (const std::string& w : r.warnings) std::printf("note: %s\n", w.c_str());
}

Status Run(const AnalyzeMultipositionArgs& a) {
  GYROCAL_ASSIGN_OR_RETURN(const analysis::MultipositionScheme scheme,
                           analysis::SchemeFromPositionCount(a.scheme));
  MultipositionOptions opt;
  opt.scheme = scheme;
  opt.latitude_deg = a.latitude_given ? a.latitude_deg : std::nan("");
  opt.height_m = a.height_m;
  opt.heading_deg = a.heading_deg;
  if (!std::isfinite(a.gravity_mps2) || a.gravity_mps2 < 0) {
    return InvalidArgumentError(fmt::format(
        "--gravity-mps2 {} must be positive (or 0 for WGS-84 normal gravity)", a.gravity_mps2));
  }
  opt.gravity_mps2 = a.gravity_mps2;
  GYROCAL_RETURN_IF_ERROR(opt.Validate());
  GYROCAL_ASSIGN_OR_RETURN(io::DataFile file, io::DataFile::Open(a.input));
  GYROCAL_ASSIGN_OR_RETURN(std::vector<PositionMeans> pos, ReadPositions(file));
  Result<MultipositionResult> r = analysis::AnalyzeMultiposition(pos, opt);
  if (!r.ok()) return r.status().WithContext(a.input);
  if (a.json) {
    PrintResultJson(analysis::MultipositionResultToJson(*r), {{"path", a.input}});
  } else {
    PrintTable(*r, a.input);
  }
  return Status();
}

}  // namespace

int RunAnalyzeMultiposition(const GlobalArgs&, const AnalyzeMultipositionArgs& a) {
  return ExitCode(Run(a));
}

}  // namespace gyrocal::cli
