// Choice of averaging times for Allan-type deviations.
//
//   octave     m = 1, 2, 4, ... up to m_max
//   log:N      N log-spaced m over [1, m_max], rounded and deduplicated; above
//              kLogExactMax each m is rounded to a multiple of 2^(⌊log2 m⌋−b) so that
//              the large-m points share memory passes, with b the smallest of 4…7 whose
//              rounding (at most 2^−(b+1) relative: 3.1 % … 0.4 %) is within a quarter
//              of the grid's step (log:100 at 10^8 samples: b = 4); the last point is
//              m_max exactly
//   t1,t2,...  explicit τ in seconds, each rounded to the nearest m >= 1 (the τ actually
//              used is reported)
// with m_max = ⌊(M−1)/2⌋ = ⌊N/2⌋ for N samples (the OADEV limit).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"

namespace gyrocal::analysis {

struct TauSpec {
  enum class Kind { kOctave, kLog, kExplicit };
  Kind kind = Kind::kOctave;
  int log_points = 0;          // kLog: N >= 1
  std::vector<double> taus_s;  // kExplicit: τ values in seconds, > 0

  // Parses "octave", "log:N" or a comma-separated list of seconds ("0.1,1,10").
  static Result<TauSpec> Parse(std::string_view text);
  std::string ToString() const;
};

inline constexpr std::int64_t kLogExactMax = std::int64_t{1} << 15;
inline constexpr int kLogMinBits = 4;  // coarsest rounding of large log:N m (see above)
inline constexpr int kLogMaxBits = 7;  // finest

struct AveragingFactors {
  std::vector<std::int64_t> m;     // ascending, unique
  std::vector<std::string> notes;  // explicit τ that were rounded or merged, one line each
};

// Errors: INVALID_ARGUMENT when the record is too short for any τ (N < 2), when an
// explicit τ needs m > m_max ("needs at least K samples"), or for bad parameters.
Result<AveragingFactors> SelectAveragingFactors(const TauSpec& spec, std::int64_t n_samples,
                                                double sample_rate_hz);

}  // namespace gyrocal::analysis
