// A sweep's result table (SPEC §5, paper Table exp_test): per ablation condition, the mean,
// median and standard deviation over seeds of the test MSEs, the best condition per column, and
// a two-sided Mann-Whitney U p-value of each condition against the proposed model "+D+A+C".
// Pure functions of their arguments; safe to call from several threads.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace phri {

// Summary of a sample. std is the sample standard deviation (divisor n−1); a single value has
// std 0. The median of an even count is the mean of the two middle values. An empty sample has
// n = 0 and NaN for the rest. Non-finite values are left out (and not counted in n).
struct SampleSummary {
  int n = 0;
  double mean = 0;
  double median = 0;
  double std = 0;
};
SampleSummary summarize(const std::vector<double>& values);

// The two-sided Mann-Whitney U test of samples x and y (non-finite values left out).
//  - u: U of x, the number of pairs (x_i, y_j) with x_i > y_j plus half the ties, i.e.
//    R_x − n_x(n_x+1)/2 with mid-ranks R over the pooled sample.
//  - exact: without ties and with n_x, n_y ≤ kExactLimit, p comes from the exact distribution
//    of U (all C(n_x+n_y, n_x) orderings equally likely): p = min(1, 2·P(U ≥ max(U, n_x·n_y−U))).
//  - otherwise the normal approximation with tie correction and continuity correction:
//    σ² = n_x·n_y/12 · ((N+1) − Σ(t³−t)/(N(N−1))) over tie groups of size t, N = n_x+n_y,
//    z = (|U − n_x·n_y/2| − 0.5)/σ, p = min(1, 2·(1 − Φ(z))); p = 1 when σ = 0 (all tied).
// These are scipy.stats.mannwhitneyu's definitions (method "exact" / "asymptotic",
// use_continuity=True). Empty when either sample is empty.
struct MannWhitney {
  static constexpr int kExactLimit = 50;
  double u = 0;
  double p = 1;
  bool exact = false;
};
std::optional<MannWhitney> mann_whitney_u(const std::vector<double>& x,
                                          const std::vector<double>& y);

// One finished job's test metrics.
struct JobResult {
  std::string condition;  // e.g. "+D+A+C"
  int64_t seed = 0;       // carried for the caller; the test is unpaired
  double action_mse = 0;
  double obs_mse = 0;
  double policy_mse = 0;
};

struct SweepTableRow {
  std::string condition;
  int n = 0;  // jobs with results
  SampleSummary action_mse, obs_mse, policy_mse;
  // Against kReferenceCondition; empty for the reference itself, or when either side has no
  // finite values.
  std::optional<double> p_action, p_obs, p_policy;
};

struct SweepTable {
  static constexpr const char* kReferenceCondition = "+D+A+C";
  std::vector<SweepTableRow> rows;
  // The condition with the lowest mean per column (the first row on a tie); empty when no row
  // has a value in that column.
  std::string best_action_mse, best_obs_mse, best_policy_mse;
};

// Rows in the order of `conditions` (conditions without results get n = 0 rows), then any
// other condition found in results, in order of first appearance.
SweepTable build_sweep_table(const std::vector<JobResult>& results,
                             const std::vector<std::string>& conditions = {});

}  // namespace phri
