// Summary statistics and the two-sided Mann-Whitney U test, with the definitions SPEC §5 uses
// for the sweep table (scipy.stats.mannwhitneyu: exact without ties for samples up to 50,
// otherwise the normal approximation with tie and continuity corrections).

export const mean = (xs) => xs.reduce((a, b) => a + b, 0) / xs.length;

// Population standard deviation, as the server's table.
export function std(xs) {
  const m = mean(xs);
  return Math.sqrt(mean(xs.map((x) => (x - m) ** 2)));
}

export function median(xs) {
  const s = [...xs].sort((a, b) => a - b);
  const h = Math.floor(s.length / 2);
  return s.length % 2 ? s[h] : (s[h - 1] + s[h]) / 2;
}

// Mid-ranks (1-based) of values, and the tie-group sizes.
function ranks(values) {
  const order = values.map((v, i) => [v, i]).sort((a, b) => a[0] - b[0]);
  const rank = new Array(values.length);
  const ties = [];
  for (let i = 0; i < order.length; ) {
    let j = i;
    while (j + 1 < order.length && order[j + 1][0] === order[i][0]) j++;
    for (let k = i; k <= j; k++) rank[order[k][1]] = (i + j) / 2 + 1;
    ties.push(j - i + 1);
    i = j + 1;
  }
  return { rank, ties };
}

// P(U ≥ u) under H0 for sample sizes m, n: counts orderings with f(m,n,u) = f(m-1,n,u-n) + f(m,n-1,u).
function exactUpperTail(u, m, n) {
  let f = Array.from({ length: n + 1 }, () => [1]); // f[j] = distribution for (0, j)
  for (let i = 1; i <= m; i++) {
    const g = [[1]];
    for (let j = 1; j <= n; j++) {
      const row = new Array(i * j + 1).fill(0);
      f[j].forEach((c, k) => (row[k + j] += c)); // the largest value belongs to x: U grows by j
      g[j - 1].forEach((c, k) => (row[k] += c)); // it belongs to y
      g.push(row);
    }
    f = g;
  }
  const dist = f[n];
  const total = dist.reduce((a, b) => a + b, 0);
  return dist.reduce((acc, c, k) => (k >= u ? acc + c : acc), 0) / total;
}

// erfc by Abramowitz & Stegun 7.1.26 (absolute error below 1.5e-7), enough for a p-value shown
// with three digits.
function erfc(x) {
  const t = 1 / (1 + 0.3275911 * Math.abs(x));
  const poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
  const r = poly * Math.exp(-x * x);
  return x >= 0 ? r : 2 - r;
}

// Two-sided p-value of x against y, or null when either is empty.
export function mannWhitneyP(xIn, yIn) {
  const x = xIn.filter(Number.isFinite);
  const y = yIn.filter(Number.isFinite);
  const m = x.length;
  const n = y.length;
  if (m === 0 || n === 0) return null;
  const { rank, ties } = ranks([...x, ...y]);
  const u = rank.slice(0, m).reduce((a, b) => a + b, 0) - (m * (m + 1)) / 2;
  const hasTies = ties.some((t) => t > 1);
  if (!hasTies && m <= 50 && n <= 50) {
    return Math.min(1, 2 * exactUpperTail(Math.max(u, m * n - u), m, n));
  }
  const N = m + n;
  const tieTerm = ties.reduce((a, t) => a + t ** 3 - t, 0) / (N * (N - 1));
  const sigma = Math.sqrt(((m * n) / 12) * (N + 1 - tieTerm));
  if (sigma === 0) return 1;
  const z = (Math.abs(u - (m * n) / 2) - 0.5) / sigma;
  return Math.min(1, erfc(z / Math.SQRT2));
}
