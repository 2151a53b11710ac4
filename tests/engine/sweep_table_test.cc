#include "phri/sweep_table.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace phri {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(SampleSummary, MeanMedianSampleStd) {
  const SampleSummary s = summarize({4, 1, 3, 2});
  EXPECT_EQ(s.n, 4);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);  // even count: mean of the two middle values
  // Σ(x − 2.5)² = 5, divided by n − 1 = 3.
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(5.0 / 3.0));
  const SampleSummary odd = summarize({9, 1, 5});
  EXPECT_DOUBLE_EQ(odd.median, 5.0);
  EXPECT_DOUBLE_EQ(odd.std, 4.0);  // Σ = 16 + 16 + 0 = 32, / 2 = 16
}

TEST(SampleSummary, SingleEmptyAndNonFinite) {
  const SampleSummary one = summarize({0.7});
  EXPECT_EQ(one.n, 1);
  EXPECT_EQ(one.std, 0.0);
  EXPECT_EQ(one.median, 0.7);
  const SampleSummary none = summarize({});
  EXPECT_EQ(none.n, 0);
  EXPECT_TRUE(std::isnan(none.mean));
  EXPECT_TRUE(std::isnan(none.median));
  EXPECT_TRUE(std::isnan(none.std));
  const SampleSummary some = summarize({1.0, kNaN, 3.0, INFINITY});
  EXPECT_EQ(some.n, 2);
  EXPECT_DOUBLE_EQ(some.mean, 2.0);
}

TEST(MannWhitney, SmallestCaseByEnumeration) {
  // x = {1, 3}, y = {2, 4}: U_x = 1 (only 3 > 2). The 6 orderings of two x's and two y's give
  // U = 0, 1, 2, 2, 3, 4, so P(U ≥ max(1, 4 − 1) = 3) = 2/6 and p = 2·2/6 = 2/3.
  auto r = mann_whitney_u({1, 3}, {2, 4});
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->exact);
  EXPECT_EQ(r->u, 1.0);
  EXPECT_NEAR(r->p, 2.0 / 3.0, 1e-15);
}

TEST(MannWhitney, ScipyDocumentationExample) {
  // scipy.stats.mannwhitneyu's own example (males vs females): U1 = 17; exact p = 0.111…
  // (P(U ≥ 17) = 7/126: the partitions of at most 3 in a 5×4 box), asymptotic p =
  // 0.11134688653314041 (σ² = 20/12·10, z = (17 − 10 − 0.5)/σ).
  const std::vector<double> males{19, 22, 16, 29, 24}, females{20, 11, 17, 12};
  auto r = mann_whitney_u(males, females);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->exact);
  EXPECT_EQ(r->u, 17.0);
  EXPECT_NEAR(r->p, 0.1111111111111111, 1e-15);
  // Symmetric in the samples apart from U.
  auto swapped = mann_whitney_u(females, males);
  EXPECT_EQ(swapped->u, 3.0);
  EXPECT_NEAR(swapped->p, r->p, 1e-15);
}

TEST(MannWhitney, TiesUseNormalApproximationWithCorrections) {
  // x = {1,2,2,3,4}, y = {2,3,5,6,6,7}. Pooled mid-ranks: 1→1, 2→3 (ranks 2–4), 3→5.5,
  // 4→7, 5→8, 6→9.5, 7→11, so R_x = 1+3+3+5.5+7 = 19.5 and U_x = 19.5 − 15 = 4.5.
  // Ties (3, 2, 2): Σ(t³−t) = 36; σ² = 30/12·(12 − 36/110) = 29.1818…;
  // z = (max(4.5, 25.5) − 15 − 0.5)/σ = 10/5.40202 = 1.85116; p = 2(1 − Φ(z)) = 0.0641466187…
  // (scipy: mannwhitneyu(x, y) → statistic 4.5, pvalue 0.06414661873440443).
  auto r = mann_whitney_u({1, 2, 2, 3, 4}, {2, 3, 5, 6, 6, 7});
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->exact);
  EXPECT_EQ(r->u, 4.5);
  EXPECT_NEAR(r->p, 0.06414661873440443, 1e-12);
}

TEST(MannWhitney, TwentyAgainstTwentyExact) {
  // The paper preset's sample sizes, no ties. Exact: 9264585377 of the C(40,20) = 137846528820
  // orderings have U ≥ 256 (= 400 − 144), p = 2·that/C(40,20) = 0.13441884182804045; the
  // counts come from the Gaussian binomial coefficient [40 choose 20]_q, a different route than
  // the recurrence in the code. (The asymptotic value would be 0.1332831707493.)
  const std::vector<double> x{0.0, 0.87, 2.48, 4.83,  7.92,  4.45,  9.02,  7.03,  5.78,  5.27,
                              5.5, 6.47, 8.18, 10.63, 13.82, 10.45, 15.12, 13.23, 12.08, 11.67};
  const std::vector<double> y{1.7,  2.61,  4.1,  6.17,  8.82,  6.95,  5.66,  10.05, 9.92,  10.37,
                              11.4, 13.01, 10.1, 12.87, 11.12, 15.05, 14.46, 14.45, 15.02, 16.17};
  auto r = mann_whitney_u(x, y);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->exact);
  EXPECT_EQ(r->u, 144.0);
  EXPECT_NEAR(r->p, 0.13441884182804045, 1e-13);
}

TEST(MannWhitney, LargeSamplesWithoutTiesUseNormalApproximation) {
  // x = 0…59, y = 20.25…89.25: U_x = Σ_i #{y < i} = Σ_{i=21}^{59} (i − 20) = 780; no ties, so
  // σ² = 60·70·131/12; z = (4200 − 780 − 2100 − 0.5)/σ; p = 7.171586165991682e-10.
  std::vector<double> x, y;
  for (int i = 0; i < 60; ++i) x.push_back(i);
  for (int i = 0; i < 70; ++i) y.push_back(i + 20.25);
  auto r = mann_whitney_u(x, y);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->exact);
  EXPECT_EQ(r->u, 780.0);
  EXPECT_NEAR(r->p, 7.171586165991682e-10, 1e-19);
}

TEST(MannWhitney, DegenerateSamples) {
  EXPECT_FALSE(mann_whitney_u({}, {1, 2}).has_value());
  EXPECT_FALSE(mann_whitney_u({kNaN}, {1, 2}).has_value());
  // Everything tied: no evidence at all.
  auto tied = mann_whitney_u({3, 3, 3}, {3, 3});
  ASSERT_TRUE(tied.has_value());
  EXPECT_EQ(tied->p, 1.0);
  // Interleaved samples: U at its centre, 2·P(U ≥ 2) = 2·4/6, clipped to 1.
  auto same = mann_whitney_u({1, 4}, {2, 3});
  EXPECT_EQ(same->u, 2.0);
  EXPECT_EQ(same->p, 1.0);
}

std::vector<JobResult> sample_results() {
  // +D+A+C best in action and obs; -D-A-C best in policy; +D-A+C only one seed.
  return {
      {"-D-A-C", 0, 0.90, 0.50, 0.20}, {"+D+A+C", 0, 0.30, 0.20, 0.40},
      {"-D-A-C", 1, 0.92, 0.55, 0.22}, {"+D+A+C", 1, 0.32, 0.25, 0.42},
      {"-D-A-C", 2, 0.91, 0.52, 0.21}, {"+D+A+C", 2, 0.31, 0.21, 0.41},
      {"+D-A+C", 0, 0.50, 0.40, 0.60},
  };
}

TEST(SweepTable, RowsSummariesBestAndPValues) {
  const SweepTable t = build_sweep_table(sample_results(), {"+D+A+C", "+D+A-C", "-D-A-C"});
  ASSERT_EQ(t.rows.size(), 4u);
  EXPECT_EQ(t.rows[0].condition, "+D+A+C");
  EXPECT_EQ(t.rows[1].condition, "+D+A-C");  // listed, no results
  EXPECT_EQ(t.rows[2].condition, "-D-A-C");
  EXPECT_EQ(t.rows[3].condition, "+D-A+C");  // not listed: appended

  const SweepTableRow& ref = t.rows[0];
  EXPECT_EQ(ref.n, 3);
  EXPECT_NEAR(ref.action_mse.mean, 0.31, 1e-12);
  EXPECT_NEAR(ref.action_mse.median, 0.31, 1e-12);
  EXPECT_NEAR(ref.action_mse.std, 0.01, 1e-12);
  EXPECT_NEAR(ref.obs_mse.median, 0.21, 1e-12);
  EXPECT_FALSE(ref.p_action.has_value());  // the reference itself
  EXPECT_FALSE(ref.p_obs.has_value());
  EXPECT_FALSE(ref.p_policy.has_value());

  EXPECT_EQ(t.rows[1].n, 0);
  EXPECT_TRUE(std::isnan(t.rows[1].action_mse.mean));
  EXPECT_FALSE(t.rows[1].p_action.has_value());

  // 3 vs 3, complete separation: exact p = 2·1/C(6,3) = 0.1 in every column (policy below
  // the reference's, the others above).
  ASSERT_TRUE(t.rows[2].p_action.has_value());
  EXPECT_NEAR(*t.rows[2].p_action, 0.1, 1e-15);
  EXPECT_NEAR(*t.rows[2].p_obs, 0.1, 1e-15);
  ASSERT_TRUE(t.rows[2].p_policy.has_value());
  EXPECT_NEAR(*t.rows[2].p_policy, 0.1, 1e-15);
  // 1 vs 3, above all three: p = 2·1/C(4,1) = 0.5.
  EXPECT_NEAR(*t.rows[3].p_action, 0.5, 1e-15);
  EXPECT_NEAR(*t.rows[3].p_policy, 0.5, 1e-15);
  EXPECT_EQ(t.rows[3].action_mse.std, 0.0);

  EXPECT_EQ(t.best_action_mse, "+D+A+C");
  EXPECT_EQ(t.best_obs_mse, "+D+A+C");
  EXPECT_EQ(t.best_policy_mse, "-D-A-C");
}

TEST(SweepTable, NoReferenceMeansNoPValues) {
  std::vector<JobResult> results = sample_results();
  results.erase(std::remove_if(results.begin(), results.end(),
                               [](const JobResult& r) { return r.condition == "+D+A+C"; }),
                results.end());
  const SweepTable t = build_sweep_table(results);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].condition, "-D-A-C");  // first appearance
  for (const auto& row : t.rows) {
    EXPECT_FALSE(row.p_action.has_value());
    EXPECT_FALSE(row.p_obs.has_value());
    EXPECT_FALSE(row.p_policy.has_value());
  }
  EXPECT_EQ(t.best_action_mse, "+D-A+C");
}

TEST(SweepTable, EmptyAndTiedBest) {
  const SweepTable empty = build_sweep_table({});
  EXPECT_TRUE(empty.rows.empty());
  EXPECT_EQ(empty.best_action_mse, "");
  // Equal means: the first row wins.
  const SweepTable tied = build_sweep_table({{"a", 0, 1.0, 1.0, 1.0}, {"b", 0, 1.0, 2.0, 0.5}});
  EXPECT_EQ(tied.best_action_mse, "a");
  EXPECT_EQ(tied.best_obs_mse, "a");
  EXPECT_EQ(tied.best_policy_mse, "b");
  // A failed metric (NaN) is left out of its column but the job still counts in n.
  const SweepTable nan = build_sweep_table({{"a", 0, kNaN, 1.0, 1.0}, {"a", 1, 2.0, 1.0, 1.0}});
  EXPECT_EQ(nan.rows[0].n, 2);
  EXPECT_EQ(nan.rows[0].action_mse.n, 1);
  EXPECT_EQ(nan.rows[0].action_mse.mean, 2.0);
}

}  // namespace
}  // namespace phri
