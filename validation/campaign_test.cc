// Validation campaigns at small M: every run completes, every metric with a stated truth is
// compared, and the statistics are those of the runs (docs/validation.md). The campaign
// at M = 200 is in docs/validation.md; here M is small, so the bounds are loose ones that a
// right uncertainty meets with near certainty: |x − truth| ≤ 5u in every run (a normal draw
// beyond 5σ has probability 6·10⁻⁷).
#include "gyrocal/validation/campaign.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "gyrocal/validation/truth.h"

namespace gyrocal::validation {
namespace {

const MetricSummary* Find(const CampaignResult& r, const std::string& key) {
  for (const MetricSummary& m : r.metrics) {
    if (m.metric == key) return &m;
  }
  return nullptr;
}

TEST(CampaignTest, RateScaleFactorRunsCompareEveryMetricWithItsTruth) {
  CampaignOptions o;
  o.procedure = "rate_scale_factor";
  o.runs = 4;
  o.seed = 11;
  o.jobs = 2;
  int calls = 0;
  o.progress = [&](int done, int total) {
    ++calls;
    EXPECT_LE(done, total);
  };
  Result<CampaignResult> r = RunCampaign(o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(r->failed_runs, 0) << (r->failures.empty() ? "" : r->failures.front());
  for (const char* key :
       {"rate.scale_factor", "rate.bias", "rate.nonlinearity_ppm", "rate.asymmetry_ppm"}) {
    const MetricSummary* m = Find(*r, key);
    ASSERT_NE(m, nullptr) << key;
    EXPECT_EQ(m->runs, 4) << key;
    EXPECT_LE(m->max_abs_normalized_error, 5) << key;
    EXPECT_GT(m->mean_standard_uncertainty, 0) << key;
    EXPECT_GE(m->rms_normalized_error, std::abs(m->mean_normalized_error)) << key;
  }
  // The scale factor's u holds the certificate's 5e-6 relative: the mean u is at least it.
  const MetricSummary* k = Find(*r, "rate.scale_factor");
  ASSERT_NE(k, nullptr);
  EXPECT_GE(k->mean_standard_uncertainty, 5e-6 * 6.6);
  // The nonlinearity carries the noise of its largest residual (docs/methods.md §5).
  const MetricSummary* nl = Find(*r, "rate.nonlinearity_ppm");
  ASSERT_NE(nl, nullptr);
  EXPECT_EQ(nl->runs, 4);
  EXPECT_EQ(nl->not_evaluated, 0);
  EXPECT_LE(nl->max_abs_normalized_error, 5);
  const nlohmann::json j = r->ToJson();
  for (const char* key : {"runs", "mean_normalized_error", "rms_normalized_error", "coverage_95",
                          "mean_standard_uncertainty", "mean_expanded_uncertainty"}) {
    EXPECT_TRUE(j.at("metrics").at(0).contains(key)) << key;
  }
}

// Every procedure runs twice: each metric the procedure reports with a stated truth is
// compared in both runs, within 5u.
TEST(CampaignTest, EveryProcedureComparesItsMetricsWithTheTruth) {
  const std::map<std::string, std::vector<std::string>> want = {
      {"multiposition", {"accel.bias_x_mps2", "gyro.bias_z_dph", "gyro.scale_misalignment_zz"}},
      {"rate_scale_factor", {"rate.scale_factor", "rate.bias", "rate.asymmetry_ppm"}},
      {"allan_variance", {"allan.arw_deg_per_sqrt_h"}},
      {"frequency_response", {"response.dc_sensitivity", "response.delay_s"}},
      {"shock_delay", {"shock.sensitivity", "shock.delay_s", "shock.delay_s_w10ms"}},
  };
  ASSERT_EQ(ValidationProcedures().size(), want.size());
  for (const std::string& proc : ValidationProcedures()) {
    CampaignOptions o;
    o.procedure = proc;
    o.runs = 2;
    o.seed = 5;
    o.jobs = 2;
    Result<CampaignResult> r = RunCampaign(o);
    ASSERT_TRUE(r.ok()) << proc << ": " << r.status();
    EXPECT_EQ(r->failed_runs, 0) << proc << ": " << (r->failures.empty() ? "" : r->failures[0]);
    ASSERT_TRUE(want.contains(proc)) << proc;
    for (const std::string& key : want.at(proc)) {
      const MetricSummary* m = Find(*r, key);
      ASSERT_NE(m, nullptr) << proc << ": " << key;
      EXPECT_EQ(m->runs, 2) << key;
      EXPECT_LE(m->max_abs_normalized_error, 5) << key;
    }
  }
}

TEST(CampaignTest, UnknownProceduresAndNoRunsAreRefused) {
  CampaignOptions o;
  o.procedure = "rate_scalefactor";
  Result<CampaignResult> r = RunCampaign(o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("rate_scale_factor"), std::string::npos);
  o.procedure = "rate_scale_factor";
  o.runs = 0;
  EXPECT_EQ(RunCampaign(o).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace gyrocal::validation
