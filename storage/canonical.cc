#include "gyrocal/storage/canonical.h"

#include <openssl/evp.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <memory>

#include "gyrocal/common/check.h"

namespace gyrocal::storage {

std::string Sha256Hex(std::string_view bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  // One-shot EVP_Digest: no context to leak; failure means OpenSSL itself is broken.
  const int ok = EVP_Digest(bytes.data(), bytes.size(), md.data(), &len, EVP_sha256(), nullptr);
  GYROCAL_CHECK(ok == 1 && len == 32, "EVP_Digest(SHA-256) failed");
  return LowerHex(md.data(), len);
}

std::string LowerHex(const unsigned char* bytes, std::size_t n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out(2 * n, '0');
  for (std::size_t i = 0; i < n; ++i) {
    out[2 * i] = kHex[bytes[i] >> 4];
    out[2 * i + 1] = kHex[bytes[i] & 0xf];
  }
  return out;
}

void AppendField(std::string& out, std::string_view field) {
  out += std::to_string(field.size());
  out += ':';
  out += field;
  out += ',';
}

std::string FormatDouble(double v) {
  std::array<char, 64> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

namespace {
std::string Opt(const std::optional<double>& v) { return v ? FormatDouble(*v) : std::string(); }

// What a metrics row stored before migration 6 reads as: k = 2, dof unknown, evaluated.
bool AtPreMigration6Defaults(const Metric& m) {
  return m.coverage_factor == 2 && !m.dof && m.uncertainty_evaluated;
}

// A verdict as every verdict was before decision rules: simple acceptance, PASS or FAIL, no
// guard band and no reason. A result of such verdicts without a limits revision has no
// decisions trailer, so the hashes of results stored before keep their value.
bool HasOnlyTheOriginalFields(const Verdict& v) {
  const Decision d = DecisionOf(v);
  return v.rule == DecisionRule::kSimpleAcceptance &&
         (d == Decision::kPass || d == Decision::kFail) && v.guard_band_multiple == 0 &&
         v.expanded_uncertainty == 0 && v.guard_band == 0 && v.reason.empty();
}
}  // namespace

std::string AuditCanonical(const AuditEntry& e) {
  std::string out = "gyrocal-audit-v1";
  AppendField(out, std::to_string(e.id));
  AppendField(out, std::to_string(e.at_us));
  AppendField(out, e.actor);
  AppendField(out, e.action);
  AppendField(out, e.entity_type);
  AppendField(out, e.entity_id);
  AppendField(out, e.reason);
  AppendField(out, e.details_json);
  return out;
}

std::string AuditEntryHash(const AuditEntry& e) {
  return Sha256Hex(e.prev_hash + AuditCanonical(e));
}

std::string ResultCanonical(const StoredResult& s) {
  const NewResult& r = s.r;
  // v1 unless a metric carries more than v1 could say, so results stored before migration 6
  // keep their hashes; the two prefixes make the forms distinct.
  const bool v2 = !std::all_of(r.metrics.begin(), r.metrics.end(), AtPreMigration6Defaults);
  std::string out = v2 ? "gyrocal-result-v2" : "gyrocal-result-v1";
  AppendField(out, std::to_string(s.id));
  AppendField(out, std::to_string(r.job_id));
  AppendField(out, std::to_string(r.dut_id));
  AppendField(out, std::to_string(s.created_at_us));
  AppendField(out, r.summary_json);
  AppendField(out, r.software_version);
  AppendField(out, r.reference_certificate);
  AppendField(out, r.pass ? "1" : "0");
  AppendField(out, r.supersedes ? std::to_string(*r.supersedes) : std::string());
  AppendField(out, std::to_string(r.raw_blob_hashes.size()));
  for (const std::string& h : r.raw_blob_hashes) AppendField(out, h);
  AppendField(out, std::to_string(r.verdicts.size()));
  for (const Verdict& v : r.verdicts) {
    AppendField(out, v.metric);
    AppendField(out, FormatDouble(v.value));
    AppendField(out, v.unit);
    AppendField(out, Opt(v.lower));
    AppendField(out, Opt(v.upper));
    AppendField(out, v.pass ? "1" : "0");
  }
  AppendField(out, std::to_string(r.metrics.size()));
  for (const Metric& m : r.metrics) {
    AppendField(out, m.metric);
    AppendField(out, FormatDouble(m.value));
    AppendField(out, m.unit);
    AppendField(out, FormatDouble(m.uncertainty));
    AppendField(out, std::to_string(m.measured_at_us));
    if (v2) {
      AppendField(out, FormatDouble(m.coverage_factor));
      AppendField(out, Opt(m.dof));  // "inf" when infinite
      AppendField(out, m.uncertainty_evaluated ? "1" : "0");
    }
  }
  // The decision rules' fields (schema migration 7), appended only when there are any.
  const bool original = !r.limits_revision &&
                        std::all_of(r.verdicts.begin(), r.verdicts.end(), HasOnlyTheOriginalFields);
  if (original) return out;
  AppendField(out, "decisions-v1");
  AppendField(out, r.limits_revision ? std::to_string(*r.limits_revision) : std::string());
  AppendField(out, std::to_string(r.verdicts.size()));
  for (const Verdict& v : r.verdicts) {
    AppendField(out, DecisionName(DecisionOf(v)));
    AppendField(out, DecisionRuleName(v.rule));
    AppendField(out, FormatDouble(v.guard_band_multiple));
    AppendField(out, FormatDouble(v.expanded_uncertainty));
    AppendField(out, FormatDouble(v.guard_band));
    AppendField(out, v.reason);
  }
  return out;
}

std::string ResultContentHash(const StoredResult& r) { return Sha256Hex(ResultCanonical(r)); }

}  // namespace gyrocal::storage
