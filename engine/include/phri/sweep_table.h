// A sweep's result table (docs/metrics.md, paper Table exp_test): per ablation condition and per
// named metric, the mean, median and standard deviation over seeds, the best condition per metric,
// and against the proposed model "+D+A+C" a two-sided Mann-Whitney U p-value and a
// Hodges–Lehmann shift with its 95% interval. Also the Wilson interval of a proportion.
// Pure functions of their arguments; safe to call from several threads.
#pragma once

#include <cstdint>
#include <map>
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
//  - exact, while the number of splits C(n_x+n_y, n_x) is at most kExactSplits: the null
//    distribution of U over all splits of the pooled values (ties included, each split equally
//    likely), and p = min(1, 2·min(P(U ≤ u), P(U ≥ u))), the doubled smaller tail. Without ties
//    this is scipy.stats.mannwhitneyu(method="exact"); with ties the distribution is the
//    conditional one given the tied values, so p is never below 2/C(n_x+n_y, n_x).
//  - otherwise the normal approximation with tie correction and continuity correction:
//    σ² = n_x·n_y/12 · ((N+1) − Σ(t³−t)/(N(N−1))) over tie groups of size t, N = n_x+n_y,
//    z = (|U − n_x·n_y/2| − 0.5)/σ, p = min(1, 2·(1 − Φ(z))) (scipy's "asymptotic",
//    use_continuity=True), raised to 2/C(N, n_x) if below (no split can give less); p = 1 when
//    σ = 0 (all tied).
// Empty when either sample is empty.
struct MannWhitney {
  static constexpr double kExactSplits = 1e6;
  double u = 0;
  double p = 1;
  bool exact = false;
};
std::optional<MannWhitney> mann_whitney_u(const std::vector<double>& x,
                                          const std::vector<double>& y);

// The Hodges–Lehmann shift of x against y (non-finite values left out): the median of all
// n_x·n_y differences x_i − y_j, with Moses's distribution-free 95% interval
// [D_(c), D_(n_x·n_y+1−c)] over the sorted differences D. c is the largest integer with
// P(U ≤ c−1) ≤ 0.025 under the null distribution of U for continuous data: the exact one while
// C(n_x+n_y, n_x) ≤ MannWhitney::kExactSplits, otherwise
// c = ⌊n_x·n_y/2 + 0.5 − 1.959964·√(n_x·n_y·(N+1)/12)⌋. The interval covers the true shift
// with probability at least 95% (exact case, continuous data). When the samples are too small
// for any 95% interval (c < 1, e.g. 3 against 3: the most extreme split alone has probability
// 2/20), low = −∞ and high = +∞. Empty when either sample is empty.
struct ShiftEstimate {
  double shift = 0;
  double low = 0;
  double high = 0;
  bool exact = false;
};
std::optional<ShiftEstimate> hodges_lehmann(const std::vector<double>& x,
                                            const std::vector<double>& y);

// The Wilson score 95% interval of a proportion of successes out of trials (z = 1.959964):
// (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n), clipped to [0, 1]; exactly 0 below for
// 0 successes and 1 above for all. Empty when trials < 1 or successes is outside [0, trials].
struct Proportion {
  double estimate = 0;  // successes / trials
  double low = 0;
  double high = 0;
};
std::optional<Proportion> wilson_interval(int64_t successes, int64_t trials);

// One finished job's test metrics by name (e.g. "action_mse"). A metric a job lacks, or a
// non-finite value, is left out of that metric's column; the job still counts in the row's n.
struct JobResult {
  std::string condition;  // e.g. "+D+A+C"
  int64_t seed = 0;       // carried for the caller; the tests are unpaired
  std::map<std::string, double> metrics;

  JobResult() = default;
  JobResult(std::string condition, int64_t seed, std::map<std::string, double> metrics);
  // The three one-step metrics, named "action_mse", "obs_mse" and "policy_mse".
  JobResult(std::string condition, int64_t seed, double action_mse, double obs_mse,
            double policy_mse);
};

// One metric of one condition: its summary over seeds and, against the reference condition,
// the Mann-Whitney p-value and the Hodges–Lehmann shift (condition − reference). p and shift are
// empty for the reference itself, or when either side has no finite values.
struct MetricColumn {
  SampleSummary summary;
  std::optional<double> p;
  std::optional<ShiftEstimate> shift;
};

struct SweepTableRow {
  std::string condition;
  int n = 0;                                    // jobs with results
  std::map<std::string, MetricColumn> metrics;  // every metric of the table

  // The column of a metric; an empty one (n = 0, no p) for a metric the table does not have.
  const MetricColumn& column(const std::string& metric) const;
};

struct SweepTable {
  static constexpr const char* kReferenceCondition = "+D+A+C";
  std::vector<std::string> metrics;  // the metric names, in column order
  std::vector<SweepTableRow> rows;
  // Per metric, the condition with the lowest mean (the first row on a tie); "" when no row has
  // a value for it.
  std::map<std::string, std::string> best;

  // best[metric], or "" for a metric the table does not have.
  const std::string& best_of(const std::string& metric) const;
};

// Rows in the order of `conditions` (conditions without results get n = 0 rows), then any
// other condition found in results, in order of first appearance. Columns in the order of
// `metrics`, then any other metric name found in results, in order of first appearance (a
// result's own names in alphabetical order).
SweepTable build_sweep_table(const std::vector<JobResult>& results,
                             const std::vector<std::string>& conditions = {},
                             const std::vector<std::string>& metrics = {});

}  // namespace phri
