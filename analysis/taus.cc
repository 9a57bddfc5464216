#include "gyrocal/analysis/taus.h"

#include <fmt/format.h>
#include <algorithm>
#include <charconv>
#include <cmath>

namespace gyrocal::analysis {

namespace {

// The rounding quantum above kLogExactMax: 2^(floor(log2 m) - bits).
std::int64_t Quantum(std::int64_t m, int bits) {
  const int band = 63 - __builtin_clzll(static_cast<unsigned long long>(m));
  return std::int64_t{1} << (band - bits);
}

// Bits of m kept above kLogExactMax for a log grid whose neighbouring points are a
// factor 1 + step apart: the fewest of kLogMinBits..kLogMaxBits whose rounding (at most
// 2^-(bits+1) relative) stays within a quarter of the step, so rounding never merges two
// grid points and the grid stays visibly log-spaced. Coarser rounding gives the kernel
// smaller strides between the m of a shared pass, hence smaller, cache-resident row rings
// (allan_kernel.cc); a grid denser than the finest rounding merges its large m.
int RoundingBits(double step) {
  for (int bits = kLogMinBits; bits < kLogMaxBits; ++bits) {
    if (std::ldexp(1.0, -bits) <= step / 2) return bits;
  }
  return kLogMaxBits;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Rounds m to a multiple of 2^(floor(log2 m) - bits) when above kLogExactMax (see taus.h).
std::int64_t RoundForSharedPasses(double target, int bits) {
  auto m = static_cast<std::int64_t>(std::llround(target));
  if (m <= kLogExactMax) return std::max<std::int64_t>(m, 1);
  const std::int64_t q = Quantum(m, bits);
  return std::max<std::int64_t>(1, std::llround(target / q) * q);
}

// The log:N grid, visited by distinct values only: from a grid point, the next index
// whose rounded value can differ is computed, so the cost is O(distinct m) even for a
// huge N (log:2147483647 on a short record is every m up to m_max).
std::vector<std::int64_t> LogGrid(int n_points, std::int64_t m_max) {
  std::vector<std::int64_t> out;
  if (m_max <= 1 || n_points == 1) return {1};
  const double log_max = std::log(static_cast<double>(m_max));
  const double last = static_cast<double>(n_points - 1);
  const int bits = RoundingBits(std::expm1(log_max / last));
  for (double i = 0; i <= last;) {
    const std::int64_t m =
        i == last ? m_max
                  : std::min(RoundForSharedPasses(std::exp(log_max * i / last), bits), m_max);
    if (out.empty() || m != out.back()) out.push_back(m);
    if (i == last) break;
    // Rounding changes once the grid value reaches m + q/2 (q = 1 or the quantum).
    const double q = m < kLogExactMax ? 1.0 : static_cast<double>(Quantum(m, bits));
    const double next = std::floor(std::log(static_cast<double>(m) + 0.5 * q) * last / log_max);
    i = std::min(last, std::max(i + 1, next));
  }
  return out;
}

}  // namespace

Result<TauSpec> TauSpec::Parse(std::string_view text) {
  text = Trim(text);
  TauSpec spec;
  if (text.empty() || text == "octave") return spec;
  if (text.starts_with("log:")) {
    std::string_view n = Trim(text.substr(4));
    int points = 0;
    auto [p, ec] = std::from_chars(n.data(), n.data() + n.size(), points);
    if (ec != std::errc() || p != n.data() + n.size() || points < 1) {
      return InvalidArgumentError(
          fmt::format("bad tau list '{}': log:N needs a whole number N >= 1 (e.g. log:100)", text));
    }
    spec.kind = Kind::kLog;
    spec.log_points = points;
    return spec;
  }
  spec.kind = Kind::kExplicit;
  while (!text.empty()) {
    std::size_t comma = text.find(',');
    std::string_view item = Trim(text.substr(0, comma));
    double tau = 0;
    auto [p, ec] = std::from_chars(item.data(), item.data() + item.size(), tau);
    if (item.empty() || ec != std::errc() || p != item.data() + item.size()) {
      return InvalidArgumentError(fmt::format(
          "bad tau list: '{}' is not a number (expected octave, log:N or seconds like 0.1,1,10)",
          item));
    }
    if (!std::isfinite(tau) || tau <= 0) {
      return InvalidArgumentError(fmt::format("bad tau list: tau {} s must be > 0", item));
    }
    spec.taus_s.push_back(tau);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
    if (Trim(text).empty()) return InvalidArgumentError("bad tau list: trailing comma");
  }
  return spec;
}

std::string TauSpec::ToString() const {
  switch (kind) {
    case Kind::kOctave:
      return "octave";
    case Kind::kLog:
      return fmt::format("log:{}", log_points);
    case Kind::kExplicit: {
      std::string s;
      for (double t : taus_s) {
        if (!s.empty()) s += ',';
        s += fmt::format("{}", t);
      }
      return s;
    }
  }
  return "octave";
}

Result<AveragingFactors> SelectAveragingFactors(const TauSpec& spec, std::int64_t n_samples,
                                                double sample_rate_hz) {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0) {
    return InvalidArgumentError("sample rate must be a finite number > 0 Hz");
  }
  const std::int64_t m_max = n_samples / 2;  // floor((M - 1) / 2) with M = N + 1
  if (m_max < 1) {
    return InvalidArgumentError(fmt::format(
        "too few samples for an Allan deviation: {} given, at least 2 needed", n_samples));
  }
  AveragingFactors out;
  switch (spec.kind) {
    case TauSpec::Kind::kOctave:
      for (std::int64_t m = 1; m <= m_max; m *= 2) out.m.push_back(m);
      break;
    case TauSpec::Kind::kLog:
      if (spec.log_points < 1) return InvalidArgumentError("log:N needs N >= 1");
      // The last point is m_max itself: it has one or two terms, so it costs nothing even
      // without a shared pass.
      out.m = LogGrid(spec.log_points, m_max);
      break;
    case TauSpec::Kind::kExplicit: {
      if (spec.taus_s.empty()) return InvalidArgumentError("empty tau list");
      for (double tau : spec.taus_s) {
        const double exact = tau * sample_rate_hz;
        // Compare as doubles first: a huge tau must not overflow the integer m.
        if (!(exact < static_cast<double>(m_max) + 0.5)) {
          return InvalidArgumentError(fmt::format(
              "tau {} s needs at least {:.0f} samples at {} Hz; the record has {} (largest tau "
              "{} s)",
              tau, 2.0 * std::max(1.0, std::round(exact)), sample_rate_hz, n_samples,
              static_cast<double>(m_max) / sample_rate_hz));
        }
        const auto m = std::max<std::int64_t>(1, std::llround(exact));
        const double used = static_cast<double>(m) / sample_rate_hz;
        if (std::abs(used - tau) > 1e-9 * std::max(tau, used)) {
          out.notes.push_back(fmt::format("tau {} s rounded to {} s (m = {})", tau, used, m));
        }
        out.m.push_back(m);
      }
      break;
    }
  }
  std::sort(out.m.begin(), out.m.end());
  const auto before = out.m.size();
  out.m.erase(std::unique(out.m.begin(), out.m.end()), out.m.end());
  if (spec.kind == TauSpec::Kind::kExplicit && out.m.size() != before) {
    out.notes.push_back(
        fmt::format("{} tau value(s) fell on the same m and were merged", before - out.m.size()));
  }
  return out;
}

}  // namespace gyrocal::analysis
