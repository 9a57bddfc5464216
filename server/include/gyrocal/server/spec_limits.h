// Spec limits checked against what the job types report (docs/api.md "Spec limits"): a
// limit's metric must be a key some job type's results carry (job_types.h metric_keys) and
// its unit one that metric is reported in for the model's channels (metric_units), so a
// misspelt key, a missing unit or a limit in another quantity's unit is refused when the
// model is created instead of turning a result into FAIL (or being skipped) later.
//
// Thread-safety: pure functions.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/common/status.h"
#include "gyrocal/storage/types.h"

namespace gyrocal::server {

// A unit in one spelling, so that equivalent spellings compare equal: spaces dropped,
// "°" → "deg", "²" → "^2", "√" → "sqrt", the words hr/hour/hours → h, sec/second(s) → s,
// degree(s) → deg, rt-h / rt(h) / rth / sqrt-h / sqrth → sqrt(h), "dph" → deg/h, a power
// written as a trailing digit after s or h ("m/s2", "deg/h2") → "^2", HZ/hz → Hz,
// PPM → ppm. Other letters keep their case ("mV" is not "MV").
std::string NormalizeUnit(std::string_view unit);

// The units metric `key` is reported in for a model whose channels have `channel_units`
// ({U} replaced by each), in the spelling results carry; empty when no job type reports
// `key`.
std::vector<std::string> MetricUnits(std::string_view key,
                                     const std::vector<std::string>& channel_units);

// Checks `limit` (named `where` in errors, e.g. "model.spec_limits[2]"): INVALID_ARGUMENT
// for a key no job type reports (listing the keys), a unit, empty included, that the
// metric is never reported in for these channels (listing the units it is), a guard band
// whose multiple is not a finite number > 0, or a multiple under simple acceptance. Returns
// the limit with its unit in the spelling the results carry and a guard band's multiple 0
// made 1 (docs/api.md "Decision rules"). The same check for a new model and for a revision
// of its limits.
Result<storage::SpecLimit> CheckSpecLimit(storage::SpecLimit limit,
                                          const std::vector<std::string>& channel_units,
                                          std::string_view where);

}  // namespace gyrocal::server
