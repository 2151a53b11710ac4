#include "phri/sweep_table.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "phri/rng.h"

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

// Brute force over every split of the pooled values into |x| and |y| (N < 31): 2U of x by
// counting pairs, and the doubled smaller tail of the observed 2U.
int twice_u_by_pairs(const std::vector<double>& x, const std::vector<double>& y) {
  int twice = 0;
  for (double a : x) {
    for (double b : y) twice += a > b ? 2 : a == b ? 1 : 0;
  }
  return twice;
}

// The counts of 2U over all splits (index 2U), by bitmask.
std::vector<int64_t> brute_force_null(const std::vector<double>& pooled, int m) {
  const int total = static_cast<int>(pooled.size());
  std::vector<int64_t> counts(2 * m * (total - m) + 1, 0);
  for (uint32_t mask = 0; mask < (1u << total); ++mask) {
    if (__builtin_popcount(mask) != m) continue;
    std::vector<double> a, b;
    for (int i = 0; i < total; ++i) ((mask >> i) & 1 ? a : b).push_back(pooled[i]);
    ++counts[twice_u_by_pairs(a, b)];
  }
  return counts;
}

double brute_force_p(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> pooled = x;
  pooled.insert(pooled.end(), y.begin(), y.end());
  const std::vector<int64_t> counts = brute_force_null(pooled, static_cast<int>(x.size()));
  const int observed = twice_u_by_pairs(x, y);
  int64_t lower = 0, upper = 0, total = 0;
  for (int v = 0; v < static_cast<int>(counts.size()); ++v) {
    total += counts[v];
    if (v <= observed) lower += counts[v];
    if (v >= observed) upper += counts[v];
  }
  return std::min(1.0, 2.0 * static_cast<double>(std::min(lower, upper)) / total);
}

TEST(MannWhitney, TiesAreExactOverAllSplits) {
  // x = {1,2,2,3,4}, y = {2,3,5,6,6,7}: U_x = 4.5 (mid-ranks 1, 3, 3, 5.5, 7 sum to 19.5).
  // C(11, 5) = 462 splits, 15 of them with U ≤ 4.5 (the smaller tail): p = 30/462. The normal
  // approximation, scipy's default here, would say 0.0641466187344.
  auto r = mann_whitney_u({1, 2, 2, 3, 4}, {2, 3, 5, 6, 6, 7});
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->exact);
  EXPECT_EQ(r->u, 4.5);
  EXPECT_NEAR(r->p, 30.0 / 462.0, 1e-15);
  EXPECT_NEAR(r->p, brute_force_p({1, 2, 2, 3, 4}, {2, 3, 5, 6, 6, 7}), 1e-15);
}

TEST(MannWhitney, TwoAgainstTwoWithTiesIsNotBelowTheFloor) {
  // x = {1, 2}, y = {3, 3}: the normal approximation with tie correction said 0.2207, below
  // what any of the C(4, 2) = 6 splits can give. Exactly: only x = {1, 2} has U = 0, p = 2/6.
  auto r = mann_whitney_u({1, 2}, {3, 3});
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->exact);
  EXPECT_EQ(r->u, 0.0);
  EXPECT_NEAR(r->p, 1.0 / 3.0, 1e-15);
  EXPECT_GE(r->p, 1.0 / 3.0);
  // Complete separation of n against n, with or without ties: never below 2/C(2n, n).
  for (int n = 1; n <= 12; ++n) {
    std::vector<double> low, high, low_tied, high_tied;
    for (int i = 0; i < n; ++i) {
      low.push_back(i);
      high.push_back(100 + i);
      low_tied.push_back(i / 2);
      high_tied.push_back(100);
    }
    const double floor = 2.0 / std::tgamma(2 * n + 1) * std::tgamma(n + 1) * std::tgamma(n + 1);
    auto plain = mann_whitney_u(low, high);
    auto tied = mann_whitney_u(low_tied, high_tied);
    EXPECT_GE(plain->p, floor * (1 - 1e-12)) << n;
    EXPECT_GE(tied->p, floor * (1 - 1e-12)) << n;
    if (n <= 11) {  // C(22, 11) = 705432 ≤ 10⁶: exact, the floor itself
      EXPECT_TRUE(plain->exact) << n;
      EXPECT_NEAR(plain->p, std::min(1.0, floor), 1e-12 * floor) << n;
    } else {
      EXPECT_FALSE(plain->exact) << n;  // C(24, 12) = 2704156
    }
  }
}

TEST(MannWhitney, ExactEqualsBruteForceOnSmallSamplesWithTies) {
  // Values from {0, 1, 2, 3}: many ties, all sizes up to 6 against 6.
  Rng rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const int m = 1 + static_cast<int>(rng.below(6)), n = 1 + static_cast<int>(rng.below(6));
    std::vector<double> x(m), y(n);
    for (double& v : x) v = static_cast<double>(rng.below(4));
    for (double& v : y) v = static_cast<double>(rng.below(4));
    auto r = mann_whitney_u(x, y);
    ASSERT_TRUE(r.has_value());
    EXPECT_TRUE(r->exact);
    EXPECT_EQ(r->u, twice_u_by_pairs(x, y) / 2.0);
    EXPECT_NEAR(r->p, brute_force_p(x, y), 1e-13) << "trial " << trial;
    // Either order, the same p.
    EXPECT_NEAR(mann_whitney_u(y, x)->p, r->p, 1e-13);
  }
}

TEST(MannWhitney, TiesBeyondTheExactLimitUseNormalApproximation) {
  // 12 against 13 with ties: C(25, 12) = 5200300 splits > 10⁶. U_x = 43; tie-corrected σ,
  // continuity correction: p = 0.05914602011076054 (docs/statistics.md's formula, evaluated
  // separately).
  const std::vector<double> x{1, 2, 2, 3, 4, 4, 4, 5, 6, 6, 7, 8};
  const std::vector<double> y{2, 3, 3, 5, 5, 6, 7, 7, 8, 8, 9, 9, 10};
  auto r = mann_whitney_u(x, y);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->exact);
  EXPECT_EQ(r->u, 43.0);
  EXPECT_NEAR(r->p, 0.05914602011076054, 1e-12);
}

TEST(MannWhitney, TwentyAgainstTwentyUsesNormalApproximation) {
  // The paper preset's sample sizes, no ties: C(40, 20) ≈ 1.4·10¹¹ splits, so the normal
  // approximation: σ² = 400·41/12, z = (256 − 200 − 0.5)/σ, p = 0.13328317074931995 (the exact
  // value would be 0.13441884182804045).
  const std::vector<double> x{0.0, 0.87, 2.48, 4.83,  7.92,  4.45,  9.02,  7.03,  5.78,  5.27,
                              5.5, 6.47, 8.18, 10.63, 13.82, 10.45, 15.12, 13.23, 12.08, 11.67};
  const std::vector<double> y{1.7,  2.61,  4.1,  6.17,  8.82,  6.95,  5.66,  10.05, 9.92,  10.37,
                              11.4, 13.01, 10.1, 12.87, 11.12, 15.05, 14.46, 14.45, 15.02, 16.17};
  auto r = mann_whitney_u(x, y);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->exact);
  EXPECT_EQ(r->u, 144.0);
  EXPECT_NEAR(r->p, 0.13328317074931995, 1e-13);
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

TEST(MannWhitney, OneAgainstManyIsExactAndCheap) {
  // 1 against 999999: C(10⁶, 1) = 10⁶ splits, still exact; the single x in the middle of a
  // block of 3 ties. U = 500000 of 999999: the doubled smaller tail is 2·500001/10⁶ > 1.
  std::vector<double> y;
  for (int i = 0; i < 999999; ++i) y.push_back(i < 499999 ? -1.0 - i : i == 499999 ? 0.0 : 1.0 + i);
  y[500000] = 0.0;
  auto r = mann_whitney_u({0.0}, y);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->exact);
  EXPECT_EQ(r->u, 499999 + 1.0);  // 499999 below, 2 tied
  EXPECT_EQ(r->p, 1.0);
  // At the bottom: U = 0, the one split of 10⁶ with x lowest, p = 2·10⁻⁶.
  auto low = mann_whitney_u({-1e9}, y);
  EXPECT_TRUE(low->exact);
  EXPECT_NEAR(low->p, 2e-6, 1e-18);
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

// Moses's rank c by enumeration: the largest c with P(U ≤ c − 1) ≤ 0.025, for distinct values.
int brute_force_moses_rank(int m, int n) {
  std::vector<double> pooled;
  for (int i = 0; i < m + n; ++i) pooled.push_back(i);
  const std::vector<int64_t> counts = brute_force_null(pooled, m);
  int64_t total = 0;
  for (int64_t c : counts) total += c;
  int c = 0;
  int64_t cumulative = 0;
  while (true) {
    cumulative += counts[2 * c];
    if (static_cast<double>(cumulative) / total > 0.025) return c;
    ++c;
  }
}

std::vector<double> sorted_differences(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> d;
  for (double a : x) {
    for (double b : y) d.push_back(a - b);
  }
  std::sort(d.begin(), d.end());
  return d;
}

TEST(HodgesLehmann, ShiftIsTheMedianOfPairwiseDifferences) {
  // x − y: 1−2, 1−4, 3−2, 3−4 = −1, −3, 1, −1 → median −1.
  auto e = hodges_lehmann({1, 3}, {2, 4});
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->shift, -1.0);
  EXPECT_TRUE(e->exact);
  // 2 against 2: the most extreme split alone has probability 1/6 > 0.025, so no interval.
  EXPECT_EQ(e->low, -INFINITY);
  EXPECT_EQ(e->high, INFINITY);
  // A pure shift is found exactly; an odd count takes the middle difference.
  auto shifted = hodges_lehmann({5.5, 6, 7, 9.25}, {0.5, 1, 2, 4.25});
  EXPECT_EQ(shifted->shift, 5.0);
  EXPECT_EQ(hodges_lehmann({10}, {1, 2, 7})->shift, 8.0);
  EXPECT_FALSE(hodges_lehmann({}, {1}).has_value());
  EXPECT_FALSE(hodges_lehmann({1}, {kNaN}).has_value());
}

TEST(HodgesLehmann, ExactIntervalEqualsEnumeration) {
  Rng rng(4);
  for (int m = 1; m <= 7; ++m) {
    for (int n = 1; n <= 7; ++n) {
      std::vector<double> x(m), y(n);
      for (double& v : x) v = 0.3 + rng.normal();
      for (double& v : y) v = rng.normal();
      auto e = hodges_lehmann(x, y);
      ASSERT_TRUE(e.has_value());
      EXPECT_TRUE(e->exact);
      const int c = brute_force_moses_rank(m, n);
      const std::vector<double> d = sorted_differences(x, y);
      if (c < 1) {
        EXPECT_EQ(e->low, -INFINITY) << m << " " << n;
        EXPECT_EQ(e->high, INFINITY) << m << " " << n;
      } else {
        EXPECT_EQ(e->low, d[c - 1]) << m << " " << n;
        EXPECT_EQ(e->high, d[d.size() - c]) << m << " " << n;
        EXPECT_LE(e->low, e->shift);
        EXPECT_GE(e->high, e->shift);
      }
    }
  }
  // The textbook critical values of the two-sided 5% Mann-Whitney test (reject when
  // U ≤ 0, 2, 23 for 4/4, 5/5, 10/10): c is one more; 3 against 3 has none.
  EXPECT_EQ(brute_force_moses_rank(3, 3), 0);
  EXPECT_EQ(brute_force_moses_rank(4, 4), 1);
  EXPECT_EQ(brute_force_moses_rank(5, 5), 3);
  std::vector<double> x, y;
  for (int i = 0; i < 10; ++i) {
    x.push_back(i * 1.1 + 0.05);
    y.push_back(i * 0.9);
  }
  const std::vector<double> d = sorted_differences(x, y);
  auto e = hodges_lehmann(x, y);
  EXPECT_TRUE(e->exact);  // C(20, 10) = 184756
  EXPECT_EQ(e->low, d[24 - 1]);
  EXPECT_EQ(e->high, d[100 - 24]);
}

TEST(HodgesLehmann, NormalApproximationBeyondTheExactLimit) {
  // x = 0…59, y = 20.25…89.25: c = ⌊2100 + 0.5 − 1.959964·√(4200·131/12)⌋ = 1680, so the
  // interval is the 1680th smallest and largest of the differences (i − j − 20.25).
  std::vector<double> x, y;
  for (int i = 0; i < 60; ++i) x.push_back(i);
  for (int i = 0; i < 70; ++i) y.push_back(i + 20.25);
  auto e = hodges_lehmann(x, y);
  ASSERT_TRUE(e.has_value());
  EXPECT_FALSE(e->exact);
  EXPECT_EQ(e->shift, -25.25);
  EXPECT_EQ(e->low, -32.25);
  EXPECT_EQ(e->high, -18.25);
}

TEST(Wilson, KnownIntervals) {
  auto eight = wilson_interval(8, 10);
  ASSERT_TRUE(eight.has_value());
  EXPECT_EQ(eight->estimate, 0.8);
  EXPECT_NEAR(eight->low, 0.49016247153664183, 1e-12);
  EXPECT_NEAR(eight->high, 0.9433178485456247, 1e-12);
  auto none = wilson_interval(0, 10);
  EXPECT_EQ(none->low, 0.0);
  EXPECT_NEAR(none->high, 0.2775327998628892, 1e-12);
  auto all = wilson_interval(10, 10);
  EXPECT_NEAR(all->low, 0.7224672001371107, 1e-12);
  EXPECT_EQ(all->high, 1.0);
  // 10 of 24 trajectories (0.42): the interval holds a half, no evidence of "below chance".
  auto ten = wilson_interval(10, 24);
  EXPECT_NEAR(ten->low, 0.24467602609811764, 1e-12);
  EXPECT_NEAR(ten->high, 0.6116533413477124, 1e-12);
  EXPECT_FALSE(wilson_interval(0, 0).has_value());
  EXPECT_FALSE(wilson_interval(3, 2).has_value());
  EXPECT_FALSE(wilson_interval(-1, 2).has_value());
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
  const SweepTable t = build_sweep_table(sample_results(), {"+D+A+C", "+D+A-C", "-D-A-C"},
                                         {"action_mse", "policy_mse"});
  // The named metrics first, then the others found (obs_mse).
  EXPECT_EQ(t.metrics, (std::vector<std::string>{"action_mse", "policy_mse", "obs_mse"}));
  ASSERT_EQ(t.rows.size(), 4u);
  EXPECT_EQ(t.rows[0].condition, "+D+A+C");
  EXPECT_EQ(t.rows[1].condition, "+D+A-C");  // listed, no results
  EXPECT_EQ(t.rows[2].condition, "-D-A-C");
  EXPECT_EQ(t.rows[3].condition, "+D-A+C");  // not listed: appended

  const SweepTableRow& ref = t.rows[0];
  EXPECT_EQ(ref.n, 3);
  EXPECT_NEAR(ref.column("action_mse").summary.mean, 0.31, 1e-12);
  EXPECT_NEAR(ref.column("action_mse").summary.median, 0.31, 1e-12);
  EXPECT_NEAR(ref.column("action_mse").summary.std, 0.01, 1e-12);
  EXPECT_NEAR(ref.column("obs_mse").summary.median, 0.21, 1e-12);
  for (const std::string& metric : t.metrics) {  // the reference itself
    EXPECT_FALSE(ref.column(metric).p.has_value()) << metric;
    EXPECT_FALSE(ref.column(metric).shift.has_value()) << metric;
  }

  EXPECT_EQ(t.rows[1].n, 0);
  EXPECT_TRUE(std::isnan(t.rows[1].column("action_mse").summary.mean));
  EXPECT_FALSE(t.rows[1].column("action_mse").p.has_value());
  EXPECT_FALSE(t.rows[1].column("action_mse").shift.has_value());

  // 3 vs 3, complete separation: exact p = 2·1/C(6,3) = 0.1 in every column (policy below
  // the reference's, the others above).
  const SweepTableRow& base = t.rows[2];
  for (const std::string& metric : t.metrics) {
    ASSERT_TRUE(base.column(metric).p.has_value()) << metric;
    EXPECT_NEAR(*base.column(metric).p, 0.1, 1e-15) << metric;
  }
  // Shift: the median of the 9 differences, e.g. action 0.90, 0.92, 0.91 − 0.30, 0.32, 0.31:
  // 0.60; 3 against 3 has no 95% interval.
  const ShiftEstimate& shift = *base.column("action_mse").shift;
  EXPECT_NEAR(shift.shift, 0.60, 1e-12);
  EXPECT_EQ(shift.low, -INFINITY);
  EXPECT_EQ(shift.high, INFINITY);
  EXPECT_NEAR(base.column("policy_mse").shift->shift, -0.20, 1e-12);
  // 1 vs 3, above all three: p = 2·1/C(4,1) = 0.5.
  EXPECT_NEAR(*t.rows[3].column("action_mse").p, 0.5, 1e-15);
  EXPECT_NEAR(*t.rows[3].column("policy_mse").p, 0.5, 1e-15);
  EXPECT_EQ(t.rows[3].column("action_mse").summary.std, 0.0);

  EXPECT_EQ(t.best_of("action_mse"), "+D+A+C");
  EXPECT_EQ(t.best_of("obs_mse"), "+D+A+C");
  EXPECT_EQ(t.best_of("policy_mse"), "-D-A-C");
  EXPECT_EQ(t.best_of("no_such_metric"), "");
  EXPECT_EQ(t.rows[0].column("no_such_metric").summary.n, 0);
}

TEST(SweepTable, MetricsAreData) {
  // Any metric names; one a job lacks is left out of its column but the job still counts.
  const std::vector<JobResult> results = {
      {"+D+A+C", 0, {{"rollout_obs_mse_k10", 1.0}, {"obs_mse", 0.1}}},
      {"+D+A+C", 1, {{"rollout_obs_mse_k10", 1.2}, {"obs_mse", 0.2}}},
      {"-D-A-C", 0, {{"rollout_obs_mse_k10", 2.0}, {"obs_mse", 0.3}}},
      {"-D-A-C", 1, {{"obs_mse", 0.4}}},
  };
  const SweepTable t = build_sweep_table(results, {}, {"obs_mse"});
  EXPECT_EQ(t.metrics, (std::vector<std::string>{"obs_mse", "rollout_obs_mse_k10"}));
  ASSERT_EQ(t.rows.size(), 2u);
  const SweepTableRow& base = t.rows[1];
  EXPECT_EQ(base.n, 2);
  EXPECT_EQ(base.column("rollout_obs_mse_k10").summary.n, 1);
  EXPECT_NEAR(*base.column("rollout_obs_mse_k10").p, 2.0 / 3.0, 1e-15);  // 1 vs 2, above both
  EXPECT_NEAR(base.column("rollout_obs_mse_k10").shift->shift, 0.9, 1e-12);
  EXPECT_EQ(t.best_of("rollout_obs_mse_k10"), "+D+A+C");
  EXPECT_EQ(t.best_of("obs_mse"), "+D+A+C");
}

TEST(SweepTable, NoReferenceMeansNoPValues) {
  std::vector<JobResult> results = sample_results();
  results.erase(std::remove_if(results.begin(), results.end(),
                               [](const JobResult& r) { return r.condition == "+D+A+C"; }),
                results.end());
  const SweepTable t = build_sweep_table(results);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].condition, "-D-A-C");  // first appearance
  // Without names given, the metrics in order of first appearance (alphabetical per result).
  EXPECT_EQ(t.metrics, (std::vector<std::string>{"action_mse", "obs_mse", "policy_mse"}));
  for (const auto& row : t.rows) {
    for (const std::string& metric : t.metrics) {
      EXPECT_FALSE(row.column(metric).p.has_value());
      EXPECT_FALSE(row.column(metric).shift.has_value());
    }
  }
  EXPECT_EQ(t.best_of("action_mse"), "+D-A+C");
}

TEST(SweepTable, EmptyAndTiedBest) {
  const SweepTable empty = build_sweep_table({});
  EXPECT_TRUE(empty.rows.empty());
  EXPECT_EQ(empty.best_of("action_mse"), "");
  // Equal means: the first row wins.
  const SweepTable tied = build_sweep_table({{"a", 0, 1.0, 1.0, 1.0}, {"b", 0, 1.0, 2.0, 0.5}});
  EXPECT_EQ(tied.best_of("action_mse"), "a");
  EXPECT_EQ(tied.best_of("obs_mse"), "a");
  EXPECT_EQ(tied.best_of("policy_mse"), "b");
  // A failed metric (NaN) is left out of its column but the job still counts in n.
  const SweepTable nan = build_sweep_table({{"a", 0, kNaN, 1.0, 1.0}, {"a", 1, 2.0, 1.0, 1.0}});
  EXPECT_EQ(nan.rows[0].n, 2);
  EXPECT_EQ(nan.rows[0].column("action_mse").summary.n, 1);
  EXPECT_EQ(nan.rows[0].column("action_mse").summary.mean, 2.0);
}

}  // namespace
}  // namespace phri
