// The noise of a DUT's channels (docs/api.md "Noise model"): checked when a model is created,
// and found for a job from the DUT's records — its model's noise model, else the noise terms
// of the DUT's latest Allan result of that channel, else none. The multi-position procedure
// turns it into the covariance of its stop means (docs/methods.md §9.5).
//
// Thread-safety: pure functions, except ResolveDutNoise, which reads the store (itself
// thread-safe).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/storage/store.h"

namespace gyrocal::server {

// Checks a model's noise model against its channels (named `where` in errors, e.g.
// "model.noise_model"): each entry's channel must be a rate (deg/s, deg/h) or acceleration
// (m/s^2) channel of the model, and each stated term's unit one of that quantity's
// (docs/api.md lists them; spellings as NormalizeUnit accepts). Values, duplicates and empty
// entries are the store's to check. Returns the entries with their units spelt as
// docs/api.md lists them (e.g. "deg/rt-hr" becomes "deg/sqrt(h)").
Result<std::vector<storage::ChannelNoise>> CheckNoiseModel(
    std::vector<storage::ChannelNoise> noise, const std::vector<storage::DutChannel>& channels,
    std::string_view where);

// A channel's noise in the units of the multi-position fit (analysis/stop_noise.h): u·√s, u,
// s and u/√s with u = deg/h for a rate channel and m/s² for an acceleration channel.
struct FitNoise {
  double white = 0;
  double bias_instability = 0;
  double correlation_time_s = 0;
  double rate_random_walk = 0;
};
// INVALID_ARGUMENT when `channel_unit` is not a rate or acceleration unit or a stated term's
// unit does not belong to it.
Result<FitNoise> NoiseInFitUnits(const storage::ChannelNoise& noise, std::string_view channel_unit);

// The noise found for one channel and where it came from.
struct ResolvedNoise {
  storage::ChannelNoise noise;  // units as stored
  // "DUT model M" or "Allan result R (job J)": what a result says it used.
  std::string source;
};

// The noise of `dut`'s channels, at most one entry per channel: first the entries of
// `model`'s noise model, in its order; then, for each other channel that an allan_variance
// job of `dut` measured (its `channel` parameter, default "out"), by channel name, the ARW,
// bias instability (as flicker: correlation time 0) and RRW of the newest result of such a
// job that reports any of them. A channel neither states is left out. Errors are the store's.
Result<std::vector<ResolvedNoise>> ResolveDutNoise(storage::Store& store, const storage::Dut& dut,
                                                   const storage::DutModel& model);

}  // namespace gyrocal::server
