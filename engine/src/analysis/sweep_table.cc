#include "phri/sweep_table.h"

#include <algorithm>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <limits>
#include <utility>

namespace phri {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kZ975 = 1.959963984540054;  // Φ⁻¹(0.975)

std::vector<double> finite(const std::vector<double>& values) {
  std::vector<double> out;
  out.reserve(values.size());
  for (double v : values) {
    if (std::isfinite(v)) out.push_back(v);
  }
  return out;
}

// C(n, k) in double (exact below 2^53); stops early and returns +∞ once it passes `cap`.
double binomial(int64_t n, int64_t k, double cap = kInf) {
  k = std::min(k, n - k);
  if (k < 0) return 0;
  double c = 1;
  for (int64_t i = 1; i <= k; ++i) {
    c = c * static_cast<double>(n - k + i) / static_cast<double>(i);
    if (c > cap) return kInf;
  }
  return std::round(c);
}

// The pooled sample sorted, as tie groups: the size of each group of equal values in increasing
// order, and how many of each group came from x.
struct Pooled {
  std::vector<int> sizes;
  std::vector<int> from_x;
};

Pooled pool(std::vector<double> x, std::vector<double> y) {
  std::vector<std::pair<double, int>> all;  // (value, 1 for x / 0 for y)
  for (double v : x) all.emplace_back(v, 1);
  for (double v : y) all.emplace_back(v, 0);
  std::sort(all.begin(), all.end());
  Pooled p;
  for (size_t i = 0; i < all.size();) {
    size_t j = i;
    int in_x = 0;
    while (j < all.size() && all[j].first == all[i].first) in_x += all[j++].second;
    p.sizes.push_back(static_cast<int>(j - i));
    p.from_x.push_back(in_x);
    i = j;
  }
  return p;
}

// 2U of the `a` items chosen from each group (`chosen`): each chosen item counts 2 per other
// item in an earlier group and 1 per other item tied with it.
int64_t twice_u(const std::vector<int>& sizes, const std::vector<int>& chosen) {
  int64_t twice = 0, others_before = 0;
  for (size_t g = 0; g < sizes.size(); ++g) {
    const int64_t others_here = sizes[g] - chosen[g];
    twice += chosen[g] * (2 * others_before + others_here);
    others_before += others_here;
  }
  return twice;
}

// The null distribution of 2U for a sample of `a` items against `b` = N − a others, over all
// C(N, a) splits of the pooled tie groups `sizes` (N = Σ sizes): counts[v] = the number of
// splits with 2U = v, v = 0 … 2ab. Dynamic programming over the groups in increasing order:
// level k holds the splits of the groups so far with k items chosen, by 2U so far (at most
// 2kb). Choosing s items of a group of t, after j chosen among c earlier items, adds
// 2s(c − j) + s(t − s) in C(t, s) ways. Counts are exact while C(N, a) < 2^63.
std::vector<int64_t> split_distribution(const std::vector<int>& sizes, int a) {
  int64_t total = 0;
  for (int t : sizes) total += t;
  const int64_t b = total - a;
  std::vector<std::vector<int64_t>> level(a + 1);
  for (int k = 0; k <= a; ++k) level[k].assign(2 * k * b + 1, 0);
  level[0][0] = 1;
  int64_t before = 0;  // items in the groups done
  for (int t : sizes) {
    // Descending k reads the lower levels before they take this group.
    for (int k = static_cast<int>(std::min<int64_t>(a, before + t)); k >= 1; --k) {
      if (before + t - k > b) continue;  // more others than there are
      for (int j = std::max(0, k - t); j < k; ++j) {
        const int64_t s = k - j;
        const int64_t shift = 2 * s * (before - j) + s * (t - s);
        const auto ways = static_cast<int64_t>(binomial(t, s));
        const std::vector<int64_t>& from = level[j];
        std::vector<int64_t>& to = level[k];
        for (size_t v = 0; v < from.size(); ++v) {
          if (from[v] != 0) to[v + shift] += ways * from[v];
        }
      }
    }
    before += t;
  }
  return level[a];
}

// min(1, 2·min(P(2U ≤ v), P(2U ≥ v))) under the distribution `counts` of 2U.
double two_sided(const std::vector<int64_t>& counts, int64_t v) {
  int64_t total = 0, lower = 0, upper = 0;
  for (size_t w = 0; w < counts.size(); ++w) {
    total += counts[w];
    if (static_cast<int64_t>(w) <= v) lower += counts[w];
    if (static_cast<int64_t>(w) >= v) upper += counts[w];
  }
  return std::min(1.0, 2.0 * static_cast<double>(std::min(lower, upper)) / total);
}

// Moses's c: the largest c with P(U ≤ c − 1) ≤ 0.025 for continuous data, 0 when none.
int64_t moses_rank(int nx, int ny, bool exact) {
  const double pairs = double(nx) * ny;
  if (!exact) {
    const double sigma = std::sqrt(pairs * (nx + ny + 1) / 12.0);
    return std::max<int64_t>(0, static_cast<int64_t>(std::floor(pairs / 2 + 0.5 - kZ975 * sigma)));
  }
  const int a = std::min(nx, ny);
  const std::vector<int64_t> counts = split_distribution(std::vector<int>(nx + ny, 1), a);
  int64_t total = 0;
  for (int64_t c : counts) total += c;
  // counts[2v] is P(U = v)·total; P(U ≤ c) ≤ 1/40 ⇔ 40·cumulative ≤ total.
  int64_t c = 0, cumulative = 0;
  while (2 * c < static_cast<int64_t>(counts.size())) {
    cumulative += counts[2 * c];
    if (40 * cumulative > total) break;
    ++c;
  }
  return c;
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
  const Pooled pooled = pool(x, y);

  MannWhitney r;
  const int64_t twice = twice_u(pooled.sizes, pooled.from_x);
  r.u = twice / 2.0;
  const int total = nx + ny;
  const double splits = binomial(total, nx, MannWhitney::kExactSplits);
  if (splits <= MannWhitney::kExactSplits) {
    r.exact = true;
    // The smaller sample's distribution is the cheaper one; p is the same from either side.
    if (nx <= ny) {
      r.p = two_sided(split_distribution(pooled.sizes, nx), twice);
    } else {
      const int64_t twice_y = 2 * int64_t{nx} * ny - twice;
      r.p = two_sided(split_distribution(pooled.sizes, ny), twice_y);
    }
    return r;
  }
  double tie_term = 0;
  for (int size : pooled.sizes) tie_term += double(size) * size * size - size;
  const double n = total, pairs = double(nx) * ny;
  const double variance = pairs / 12.0 * ((n + 1) - tie_term / (n * (n - 1)));
  if (variance <= 0) {
    r.p = 1.0;
    return r;
  }
  const double u_max = std::max(r.u, pairs - r.u);
  const double z = (u_max - pairs / 2.0 - 0.5) / std::sqrt(variance);
  const boost::math::normal standard;
  const double p = 2.0 * boost::math::cdf(boost::math::complement(standard, z));
  r.p = std::clamp(p, 2.0 / binomial(total, nx), 1.0);
  return r;
}

std::optional<ShiftEstimate> hodges_lehmann(const std::vector<double>& x_values,
                                            const std::vector<double>& y_values) {
  const std::vector<double> x = finite(x_values), y = finite(y_values);
  const int nx = static_cast<int>(x.size()), ny = static_cast<int>(y.size());
  if (nx == 0 || ny == 0) return std::nullopt;
  std::vector<double> d;
  d.reserve(size_t(nx) * ny);
  for (double xi : x) {
    for (double yj : y) d.push_back(xi - yj);
  }
  std::sort(d.begin(), d.end());
  const size_t k = d.size();
  ShiftEstimate e;
  e.shift = k % 2 == 1 ? d[k / 2] : 0.5 * (d[k / 2 - 1] + d[k / 2]);
  e.exact = binomial(nx + ny, nx, MannWhitney::kExactSplits) <= MannWhitney::kExactSplits;
  const int64_t c = moses_rank(nx, ny, e.exact);
  if (c < 1) {
    e.low = -kInf;
    e.high = kInf;
  } else {
    e.low = d[c - 1];
    e.high = d[k - c];
  }
  return e;
}

std::optional<Proportion> wilson_interval(int64_t successes, int64_t trials) {
  if (trials < 1 || successes < 0 || successes > trials) return std::nullopt;
  const double n = static_cast<double>(trials), p = successes / n, z2 = kZ975 * kZ975;
  const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double half = kZ975 * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  Proportion r;
  r.estimate = p;
  r.low = successes == 0 ? 0.0 : std::max(0.0, centre - half);
  r.high = successes == trials ? 1.0 : std::min(1.0, centre + half);
  return r;
}

JobResult::JobResult(std::string condition_name, int64_t job_seed,
                     std::map<std::string, double> values)
    : condition(std::move(condition_name)), seed(job_seed), metrics(std::move(values)) {}

JobResult::JobResult(std::string condition_name, int64_t job_seed, double action_mse,
                     double obs_mse, double policy_mse)
    : JobResult(std::move(condition_name), job_seed,
                {{"action_mse", action_mse}, {"obs_mse", obs_mse}, {"policy_mse", policy_mse}}) {}

const MetricColumn& SweepTableRow::column(const std::string& metric) const {
  static const MetricColumn kEmpty{summarize({}), std::nullopt, std::nullopt};
  auto it = metrics.find(metric);
  return it == metrics.end() ? kEmpty : it->second;
}

const std::string& SweepTable::best_of(const std::string& metric) const {
  static const std::string kNone;
  auto it = best.find(metric);
  return it == best.end() ? kNone : it->second;
}

namespace {

// `first`, then the names of `found` not in it, in order of first appearance.
std::vector<std::string> merged_order(std::vector<std::string> first,
                                      const std::vector<std::string>& found) {
  for (const std::string& name : found) {
    if (std::find(first.begin(), first.end(), name) == first.end()) first.push_back(name);
  }
  return first;
}

// One condition's values per metric.
struct ConditionValues {
  int jobs = 0;
  std::map<std::string, std::vector<double>> by_metric;
};

MetricColumn compare(const std::vector<double>& values, const ConditionValues* reference,
                     const std::string& metric) {
  MetricColumn column;
  column.summary = summarize(values);
  if (reference == nullptr) return column;
  auto ref = reference->by_metric.find(metric);
  if (ref == reference->by_metric.end()) return column;
  if (auto test = mann_whitney_u(values, ref->second)) column.p = test->p;
  column.shift = hodges_lehmann(values, ref->second);
  return column;
}

// The condition with the lowest mean of `metric`, the first row on a tie; "" when none has one.
std::string lowest_mean(const std::vector<SweepTableRow>& rows, const std::string& metric) {
  std::string name;
  double lowest = kInf;
  for (const SweepTableRow& row : rows) {
    const SampleSummary& s = row.column(metric).summary;
    if (s.n > 0 && s.mean < lowest) {
      lowest = s.mean;
      name = row.condition;
    }
  }
  return name;
}

}  // namespace

SweepTable build_sweep_table(const std::vector<JobResult>& results,
                             const std::vector<std::string>& conditions,
                             const std::vector<std::string>& metrics) {
  std::vector<std::string> found_conditions, found_metrics;
  std::map<std::string, ConditionValues> by_condition;
  for (const JobResult& r : results) {
    found_conditions.push_back(r.condition);
    ConditionValues& c = by_condition[r.condition];
    ++c.jobs;
    for (const auto& [name, value] : r.metrics) {
      found_metrics.push_back(name);
      c.by_metric[name].push_back(value);
    }
  }
  SweepTable table;
  table.metrics = merged_order(metrics, found_metrics);
  auto ref = by_condition.find(SweepTable::kReferenceCondition);
  for (const std::string& condition : merged_order(conditions, found_conditions)) {
    const ConditionValues& c = by_condition[condition];
    const bool is_reference = condition == SweepTable::kReferenceCondition;
    const ConditionValues* reference =
        is_reference || ref == by_condition.end() ? nullptr : &ref->second;
    SweepTableRow row;
    row.condition = condition;
    row.n = c.jobs;
    for (const std::string& metric : table.metrics) {
      auto values = c.by_metric.find(metric);
      row.metrics[metric] = compare(
          values == c.by_metric.end() ? std::vector<double>{} : values->second, reference, metric);
    }
    table.rows.push_back(std::move(row));
  }
  for (const std::string& metric : table.metrics)
    table.best[metric] = lowest_mean(table.rows, metric);
  return table;
}

}  // namespace phri
