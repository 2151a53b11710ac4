// The statistics of docs/statistics.md, computed again from per-seed values so that a report's
// summary.json can be checked against what the server returned (scripts/report/check-summary.mjs).
// The algorithms differ on purpose from engine/src/sweep_table.cc (direct enumeration of splits
// instead of its dynamic programme) while following the same definitions: non-finite values are
// left out, the exact tests hold while C(m+n, m) ≤ 10⁶ splits, an unbounded interval end is null.

export const EXACT_SPLITS = 1e6;
const Z975 = 1.959963984540054; // Φ⁻¹(0.975)

export const finite = (values) => values.filter((v) => typeof v === 'number' && Number.isFinite(v));

// C(n, k) in double, +∞ once it passes cap (exact below 2^53).
export function binomial(n, k, cap = Infinity) {
  k = Math.min(k, n - k);
  if (k < 0) return 0;
  let c = 1;
  for (let i = 1; i <= k; i++) {
    c = (c * (n - k + i)) / i;
    if (c > cap) return Infinity;
  }
  return Math.round(c);
}

// {n, mean, median, std}: the sample standard deviation (divisor n − 1, 0 for one value); the
// median the mean of the two middle values for an even count; null numbers without values.
export function summarize(values) {
  const x = finite(values);
  const n = x.length;
  if (n === 0) return { n, mean: null, median: null, std: null };
  const mean = x.reduce((a, v) => a + v, 0) / n;
  const ss = x.reduce((a, v) => a + (v - mean) * (v - mean), 0);
  const s = [...x].sort((a, b) => a - b);
  const median = n % 2 === 1 ? s[(n - 1) / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
  return { n, mean, median, std: n > 1 ? Math.sqrt(ss / (n - 1)) : 0 };
}

// Twice the mid-rank of every value of the pooled sample (integers), in the pooled order.
function twiceMidRanks(pooled) {
  const order = pooled.map((v, i) => [v, i]).sort((a, b) => a[0] - b[0]);
  const ranks = new Array(pooled.length);
  for (let i = 0; i < order.length;) {
    let j = i;
    while (j < order.length && order[j][0] === order[i][0]) j++;
    // positions i … j − 1 (ranks i + 1 … j): mid-rank (i + 1 + j) / 2
    for (let k = i; k < j; k++) ranks[order[k][1]] = i + 1 + j;
    i = j;
  }
  return ranks;
}

// erfc(x) for x ≥ 0 to about 1e-14 relative: the all-positive series of erf below 2, the
// continued fraction of erfc above.
export function erfc(x) {
  if (x < 0) return 2 - erfc(-x);
  if (x < 2) {
    // erf(x) = 2/√π · e^{−x²} · Σ 2ⁿ x^{2n+1} / (1·3·…·(2n+1))
    let term = x;
    let sum = x;
    for (let n = 1; n < 200; n++) {
      term *= (2 * x * x) / (2 * n + 1);
      sum += term;
      if (term < sum * 1e-17) break;
    }
    return 1 - (2 / Math.sqrt(Math.PI)) * Math.exp(-x * x) * sum;
  }
  // erfc(x) = e^{−x²}/√π · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + 2/(x + …))))), modified Lentz.
  const tiny = 1e-300;
  let f = x;
  let c = x;
  let d = 0;
  for (let n = 1; n < 500; n++) {
    const a = n / 2;
    d = x + a * d;
    d = d === 0 ? tiny : d;
    c = x + a / c;
    c = c === 0 ? tiny : c;
    d = 1 / d;
    const delta = c * d;
    f *= delta;
    if (Math.abs(delta - 1) < 1e-16) break;
  }
  return Math.exp(-x * x) / Math.sqrt(Math.PI) / f;
}

// Calls visit(sum) for the sum of `weights` over every subset of size k (C(n, k) calls).
function forEachSubsetSum(weights, k, visit) {
  const n = weights.length;
  const walk = (start, left, sum) => {
    if (left === 0) {
      visit(sum);
      return;
    }
    for (let i = start; i <= n - left; i++) walk(i + 1, left - 1, sum + weights[i]);
  };
  walk(0, k, 0);
}

// Two-sided Mann-Whitney U of x (the condition) against y (the reference):
// {u, p, exact}, or null when either side has no finite value. U counts the pairs with the
// x value larger plus half the ties. Exact while C(m+n, m) ≤ 10⁶: every split of the pooled
// values (ties as they are) into m and n is enumerated, p = min(1, 2·min(P(U ≤ u), P(U ≥ u))).
// Beyond: the normal approximation with the tie correction and a continuity correction, never
// below 2/C(m+n, m).
export function mannWhitney(xValues, yValues) {
  const x = finite(xValues);
  const y = finite(yValues);
  const m = x.length;
  const n = y.length;
  if (m === 0 || n === 0) return null;
  const pooled = [...x, ...y];
  const ranks = twiceMidRanks(pooled);
  const twiceRankSumX = ranks.slice(0, m).reduce((a, r) => a + r, 0);
  const twiceU = twiceRankSumX - m * (m + 1);
  const u = twiceU / 2;
  const N = m + n;
  if (binomial(N, m, EXACT_SPLITS) <= EXACT_SPLITS) {
    let lower = 0;
    let upper = 0;
    let total = 0;
    forEachSubsetSum(ranks, m, (sum) => {
      const v = sum - m * (m + 1);
      total++;
      if (v <= twiceU) lower++;
      if (v >= twiceU) upper++;
    });
    return { u, p: Math.min(1, (2 * Math.min(lower, upper)) / total), exact: true };
  }
  const sizes = new Map();
  for (const v of pooled) sizes.set(v, (sizes.get(v) || 0) + 1);
  let tieTerm = 0;
  for (const t of sizes.values()) tieTerm += t * t * t - t;
  const pairs = m * n;
  const variance = (pairs / 12) * (N + 1 - tieTerm / (N * (N - 1)));
  if (variance <= 0) return { u, p: 1, exact: false };
  const z = (Math.max(u, pairs - u) - pairs / 2 - 0.5) / Math.sqrt(variance);
  const p = erfc(z / Math.SQRT2);
  return { u, p: Math.min(1, Math.max(2 / binomial(N, m), p)), exact: false };
}

// The number of splits of m + n distinct values with U = 0 … mn (f(m, n, u) = f(m−1, n, u−n)
// + f(m, n−1, u)).
function uDistribution(m, n) {
  let prev = []; // f(i − 1, ·, ·) by [j][u]
  for (let i = 0; i <= m; i++) {
    const cur = [];
    for (let j = 0; j <= n; j++) {
      const row = new Array(i * j + 1).fill(0);
      if (i === 0 || j === 0) row[0] = 1;
      else {
        const a = prev[j]; // f(i − 1, j, u − j)
        const b = cur[j - 1]; // f(i, j − 1, u)
        for (let v = 0; v < row.length; v++) row[v] = (v - j >= 0 && v - j < a.length ? a[v - j] : 0) + (v < b.length ? b[v] : 0);
      }
      cur.push(row);
    }
    prev = cur;
  }
  return prev[n];
}

// Moses's c: the largest c with P(U ≤ c − 1) ≤ 2.5% for continuous data (exact while the
// splits are at most 10⁶, else ⌊mn/2 + 0.5 − 1.96·√(mn(m+n+1)/12)⌋), 0 when there is none.
export function mosesRank(m, n) {
  if (binomial(m + n, m, EXACT_SPLITS) > EXACT_SPLITS) {
    const sigma = Math.sqrt((m * n * (m + n + 1)) / 12);
    return Math.max(0, Math.floor((m * n) / 2 + 0.5 - Z975 * sigma));
  }
  const counts = uDistribution(m, n);
  const total = counts.reduce((a, c) => a + c, 0);
  let c = 0;
  let cumulative = 0;
  while (c < counts.length) {
    cumulative += counts[c];
    if (40 * cumulative > total) break;
    c++;
  }
  return c;
}

// Hodges–Lehmann shift of x (condition) against y (reference): the median of all m·n
// differences x − y, with the Moses 95% interval [c-th smallest, c-th largest]; {shift, low,
// high} with low and high null when no 95% interval exists (c < 1), or null without values.
export function hodgesLehmann(xValues, yValues) {
  const x = finite(xValues);
  const y = finite(yValues);
  if (x.length === 0 || y.length === 0) return null;
  const d = [];
  for (const a of x) for (const b of y) d.push(a - b);
  d.sort((a, b) => a - b);
  const k = d.length;
  const shift = k % 2 === 1 ? d[(k - 1) / 2] : 0.5 * (d[k / 2 - 1] + d[k / 2]);
  const c = mosesRank(x.length, y.length);
  if (c < 1) return { shift, low: null, high: null };
  return { shift, low: d[c - 1], high: d[k - c] };
}

// Wilson score 95% interval of successes of trials: {estimate, low, high}, null without trials.
export function wilson(successes, trials) {
  if (!(trials >= 1) || successes < 0 || successes > trials) return null;
  const n = trials;
  const p = successes / n;
  const z2 = Z975 * Z975;
  const centre = (p + z2 / (2 * n)) / (1 + z2 / n);
  const half = (Z975 * Math.sqrt((p * (1 - p)) / n + z2 / (4 * n * n))) / (1 + z2 / n);
  return {
    estimate: p,
    low: successes === 0 ? 0 : Math.max(0, centre - half),
    high: successes === trials ? 1 : Math.min(1, centre + half),
  };
}

// Mean and sample standard deviation over every value as the curves and open-loop routes
// compute them: a non-finite value makes both non-finite (null).
export function meanStdAll(values) {
  const v = values.map((x) => (typeof x === 'number' ? x : NaN));
  const mean = v.reduce((a, x) => a + x, 0) / v.length;
  const ss = v.reduce((a, x) => a + (x - mean) * (x - mean), 0);
  const std = v.length > 1 ? Math.sqrt(ss / (v.length - 1)) : 0;
  return { mean: Number.isFinite(mean) ? mean : null, std: Number.isFinite(std) ? std : null };
}
