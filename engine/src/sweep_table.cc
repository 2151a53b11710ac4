#include "phri/sweep_table.h"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

namespace phri {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> finite(const std::vector<double>& values) {
  std::vector<double> out;
  out.reserve(values.size());
  for (double v : values) {
    if (std::isfinite(v)) out.push_back(v);
  }
  return out;
}

// P(U ≥ u) under H0 for sample sizes m, n: counts of orderings by U, from the recurrence
// c(m, n, u) = c(m−1, n, u−n) + c(m, n−1, u) (is the largest value from the first sample or
// not), over all C(m+n, m) equally likely orderings.
double exact_upper_tail(int m, int n, double u) {
  const int max_u = m * n;
  // counts[j][v]: orderings of (i, j) samples with U = v, for the current i.
  std::vector<std::vector<double>> counts(n + 1, std::vector<double>(max_u + 1, 0.0));
  for (int j = 0; j <= n; ++j) counts[j][0] = 1.0;  // i = 0: U = 0
  for (int i = 1; i <= m; ++i) {
    std::vector<std::vector<double>> next(n + 1, std::vector<double>(max_u + 1, 0.0));
    next[0][0] = 1.0;  // j = 0: U = 0
    for (int j = 1; j <= n; ++j) {
      for (int v = 0; v <= i * j; ++v) {
        next[j][v] = next[j - 1][v] + (v >= j ? counts[j][v - j] : 0.0);
      }
    }
    counts = std::move(next);
  }
  double total = 0, upper = 0;
  for (int v = 0; v <= max_u; ++v) {
    total += counts[n][v];
    if (v >= u - 1e-9) upper += counts[n][v];
  }
  return upper / total;
}

}  // namespace

SampleSummary summarize(const std::vector<double>& values) {
  std::vector<double> x = finite(values);
  SampleSummary s;
  s.n = static_cast<int>(x.size());
  if (x.empty()) {
    s.mean = s.median = s.std = kNaN;
    return s;
  }
  double sum = 0;
  for (double v : x) sum += v;
  s.mean = sum / s.n;
  double ss = 0;
  for (double v : x) ss += (v - s.mean) * (v - s.mean);
  s.std = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  std::sort(x.begin(), x.end());
  s.median = s.n % 2 == 1 ? x[s.n / 2] : 0.5 * (x[s.n / 2 - 1] + x[s.n / 2]);
  return s;
}

std::optional<MannWhitney> mann_whitney_u(const std::vector<double>& x_values,
                                          const std::vector<double>& y_values) {
  const std::vector<double> x = finite(x_values), y = finite(y_values);
  const int nx = static_cast<int>(x.size()), ny = static_cast<int>(y.size());
  if (nx == 0 || ny == 0) return std::nullopt;

  // Mid-ranks over the pooled sample, and the tie term Σ(t³ − t).
  std::vector<std::pair<double, int>> pooled;  // (value, 0 for x / 1 for y)
  for (double v : x) pooled.emplace_back(v, 0);
  for (double v : y) pooled.emplace_back(v, 1);
  std::sort(pooled.begin(), pooled.end());
  const int total = nx + ny;
  double rank_sum_x = 0, tie_term = 0;
  for (int i = 0; i < total;) {
    int j = i;
    while (j < total && pooled[j].first == pooled[i].first) ++j;
    const double mid_rank = 0.5 * (i + 1 + j);  // ranks i+1 … j
    for (int k = i; k < j; ++k) {
      if (pooled[k].second == 0) rank_sum_x += mid_rank;
    }
    const double t = j - i;
    tie_term += t * t * t - t;
    i = j;
  }

  MannWhitney r;
  r.u = rank_sum_x - nx * (nx + 1) / 2.0;
  const double pairs = double(nx) * ny;
  const double u_max = std::max(r.u, pairs - r.u);
  if (tie_term == 0 && nx <= MannWhitney::kExactLimit && ny <= MannWhitney::kExactLimit) {
    r.exact = true;
    r.p = std::min(1.0, 2.0 * exact_upper_tail(nx, ny, u_max));
    return r;
  }
  const double n = total;
  const double variance = pairs / 12.0 * ((n + 1) - tie_term / (n * (n - 1)));
  if (variance <= 0) {
    r.p = 1.0;
    return r;
  }
  const double z = (u_max - pairs / 2.0 - 0.5) / std::sqrt(variance);
  const boost::math::normal standard;
  r.p = std::clamp(2.0 * boost::math::cdf(boost::math::complement(standard, z)), 0.0, 1.0);
  return r;
}

SweepTable build_sweep_table(const std::vector<JobResult>& results,
                             const std::vector<std::string>& conditions) {
  std::vector<std::string> order = conditions;
  for (const JobResult& r : results) {
    if (std::find(order.begin(), order.end(), r.condition) == order.end()) {
      order.push_back(r.condition);
    }
  }
  struct Columns {
    int jobs = 0;
    std::vector<double> action, obs, policy;
  };
  std::map<std::string, Columns> by_condition;
  for (const JobResult& r : results) {
    Columns& c = by_condition[r.condition];
    ++c.jobs;
    c.action.push_back(r.action_mse);
    c.obs.push_back(r.obs_mse);
    c.policy.push_back(r.policy_mse);
  }
  const Columns reference = by_condition[SweepTable::kReferenceCondition];

  auto p_value = [](const std::vector<double>& a, const std::vector<double>& b) {
    std::optional<double> p;
    if (auto test = mann_whitney_u(a, b)) p = test->p;
    return p;
  };
  SweepTable table;
  for (const std::string& condition : order) {
    const Columns& c = by_condition[condition];
    SweepTableRow row;
    row.condition = condition;
    row.n = c.jobs;
    row.action_mse = summarize(c.action);
    row.obs_mse = summarize(c.obs);
    row.policy_mse = summarize(c.policy);
    if (condition != SweepTable::kReferenceCondition) {
      row.p_action = p_value(c.action, reference.action);
      row.p_obs = p_value(c.obs, reference.obs);
      row.p_policy = p_value(c.policy, reference.policy);
    }
    table.rows.push_back(std::move(row));
  }

  auto best = [&](SampleSummary SweepTableRow::*column) {
    std::string name;
    double lowest = std::numeric_limits<double>::infinity();
    for (const SweepTableRow& row : table.rows) {
      const SampleSummary& s = row.*column;
      if (s.n > 0 && s.mean < lowest) {
        lowest = s.mean;
        name = row.condition;
      }
    }
    return name;
  };
  table.best_action_mse = best(&SweepTableRow::action_mse);
  table.best_obs_mse = best(&SweepTableRow::obs_mse);
  table.best_policy_mse = best(&SweepTableRow::policy_mse);
  return table;
}

}  // namespace phri
