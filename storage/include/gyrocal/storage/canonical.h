// The hashing rules of stored records, so that an external tool can recompute them
// (docs/storage.md "Canonical forms").
//
// Field encoding: each field is written as a netstring "<decimal byte length>:<bytes>,".
// Integers are decimal ASCII with a leading '-' when negative; absent optionals are the
// empty string; doubles are the shortest decimal that reads back to the same value
// (std::to_chars); "nan" and "-inf" never occur (rejected on input), "inf" only as the
// infinite degrees of freedom of a metric.
//
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "gyrocal/storage/types.h"

namespace gyrocal::storage {

inline constexpr std::string_view kGenesisHash =
    "0000000000000000000000000000000000000000000000000000000000000000";

// Lowercase hex SHA-256 of `bytes`.
std::string Sha256Hex(std::string_view bytes);
// Lowercase hex of `n` bytes (a digest).
std::string LowerHex(const unsigned char* bytes, std::size_t n);

// "<len>:<bytes>,".
void AppendField(std::string& out, std::string_view field);
std::string FormatDouble(double v);

// "gyrocal-audit-v1" then the fields id, at_us, actor, action, entity_type, entity_id,
// reason, details_json, each as a netstring.
std::string AuditCanonical(const AuditEntry& e);
// SHA-256 hex over prev_hash (64 ASCII hex characters) followed by AuditCanonical(e).
std::string AuditEntryHash(const AuditEntry& e);

// "gyrocal-result-v1" then id, job_id, dut_id, created_at_us, summary_json,
// software_version, reference_certificate, pass ("1"/"0"), supersedes, the count of raw
// hashes and each hash, the count of verdicts and each verdict (metric, value, unit,
// lower, upper, pass), the count of metrics and each metric (metric, value, unit,
// uncertainty, measured_at_us), in the order given. When any metric's coverage_factor,
// dof or uncertainty_evaluated differs from what a row stored before migration 6 reads as
// (2, unknown, true), the prefix is "gyrocal-result-v2" instead and every metric adds
// coverage_factor, dof (empty when unknown, "inf" when infinite) and uncertainty_evaluated
// ("1"/"0"). Then, after the metrics in either form and only when the result has a limits
// revision or a verdict with more than the original fields (a decision other than
// PASS/FAIL, a guard band, a reason): "decisions-v1", limits_revision (empty when absent),
// the count of verdicts and for each its decision name, rule name, guard_band_multiple,
// expanded_uncertainty, guard_band and reason. The two additions are independent, so the
// hashes of results stored before either (v1 or v2, with or without the trailer) stay valid.
std::string ResultCanonical(const StoredResult& r);
std::string ResultContentHash(const StoredResult& r);

}  // namespace gyrocal::storage
