#include "phri/reservoir.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>

namespace phri {
namespace {

using cdouble = std::complex<double>;

// A non-zero while drawing, kept in double until the spectral radius is known.
struct DrawnEntry {
  int32_t row;
  int32_t col;
  cdouble value;
};

bool row_major_less(int32_t r1, int32_t c1, int32_t r2, int32_t c2) {
  return r1 != r2 ? r1 < r2 : c1 < c2;
}

// Strongly connected components of the graph i → j for every entry (i, j), by Tarjan's
// algorithm without recursion. Returns the component id of every node.
std::vector<int> strongly_connected_components(int n, const std::vector<int>& start,
                                               const std::vector<int>& target,
                                               int* num_components) {
  std::vector<int> index(n, -1), low(n, 0), comp(n, -1), stack, call_node, call_edge;
  std::vector<char> on_stack(n, 0);
  int next_index = 0, components = 0;
  for (int root = 0; root < n; ++root) {
    if (index[root] >= 0) continue;
    call_node.push_back(root);
    call_edge.push_back(start[root]);
    index[root] = low[root] = next_index++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!call_node.empty()) {
      const int v = call_node.back();
      int& e = call_edge.back();
      if (e < start[v + 1]) {
        const int w = target[e++];
        if (index[w] < 0) {
          index[w] = low[w] = next_index++;
          stack.push_back(w);
          on_stack[w] = 1;
          call_node.push_back(w);
          call_edge.push_back(start[w]);
        } else if (on_stack[w]) {
          low[v] = std::min(low[v], index[w]);
        }
        continue;
      }
      if (low[v] == index[v]) {
        int w;
        do {
          w = stack.back();
          stack.pop_back();
          on_stack[w] = 0;
          comp[w] = components;
        } while (w != v);
        ++components;
      }
      call_node.pop_back();
      call_edge.pop_back();
      if (!call_node.empty()) {
        const int parent = call_node.back();
        low[parent] = std::min(low[parent], low[v]);
      }
    }
  }
  *num_components = components;
  return comp;
}

cdouble mul(cdouble a, cdouble b) {
  // Written out: std::complex's operator* guards against inf/nan through a library call, which
  // made the QR sweeps below ten times slower.
  return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}

double norm1(cdouble z) {
  return std::abs(z.real()) + std::abs(z.imag());
}

// Eigenvalues of the upper Hessenberg matrix h (destroyed) by single-shift complex QR sweeps
// with Wilkinson shifts, restricted to the active window since no Schur vectors are wanted.
// False when it does not converge within 30 sweeps per row.
bool hessenberg_eigenvalues(Eigen::MatrixXcd& h, Eigen::VectorXcd& eigenvalues) {
  const Index m = h.rows();
  const double eps = std::numeric_limits<double>::epsilon();
  cdouble* a = h.data();  // column-major: (r, c) at a[c·m + r]
  auto at = [a, m](Index r, Index c) -> cdouble& { return a[c * m + r]; };
  auto negligible = [&](Index i) {  // the subdiagonal entry (i+1, i)
    if (norm1(at(i + 1, i)) > eps * (norm1(at(i, i)) + norm1(at(i + 1, i + 1)))) return false;
    at(i + 1, i) = 0.0;
    return true;
  };
  Index iu = m - 1;
  long iter = 0, total = 0;
  while (iu > 0) {
    if (negligible(iu - 1)) {
      --iu;
      iter = 0;
      continue;
    }
    if (++total > 30 * m) return false;
    ++iter;
    Index il = iu - 1;
    while (il > 0 && !negligible(il - 1)) --il;

    cdouble shift;
    if (iter == 10 || iter == 30) {  // exceptional shifts, as LAPACK's and Eigen's
      shift =
          std::abs(at(iu, iu - 1).real()) + (iu >= 2 ? std::abs(at(iu - 1, iu - 2).real()) : 0.0);
    } else {  // the eigenvalue of the trailing 2×2 block closer to h(iu, iu)
      const cdouble p = at(iu - 1, iu - 1), q = at(iu - 1, iu), r = at(iu, iu - 1), d = at(iu, iu);
      const cdouble tr = p + d, det = mul(p, d) - mul(q, r);
      const cdouble disc = std::sqrt(0.25 * mul(tr, tr) - det);
      cdouble e1 = 0.5 * tr + disc, e2 = 0.5 * tr - disc;
      if (std::abs(e1) > std::abs(e2)) {
        e2 = det / e1;  // the smaller root from the product, without cancellation
      } else if (std::abs(e2) > 0.0) {
        e1 = det / e2;
      }
      shift = std::abs(e1 - d) < std::abs(e2 - d) ? e1 : e2;
    }

    // One implicit QR sweep: a rotation of rows/cols (il, il+1) makes a bulge that the next
    // rotations chase down to row iu. G = [c s; −s̄ c] with real c.
    for (Index i = il; i < iu; ++i) {
      const cdouble x = i == il ? at(il, il) - shift : at(i, i - 1);
      const cdouble y = i == il ? at(il + 1, il) : at(i + 1, i - 1);
      const double nx = std::norm(x), ny = std::norm(y);
      double c = 1.0;
      cdouble s = 0.0;
      if (ny > 0.0 && nx == 0.0) {
        c = 0.0;
        s = std::conj(y) / std::sqrt(ny);
      } else if (ny > 0.0) {
        const double radius = std::sqrt(nx + ny), ax = std::sqrt(nx);
        c = ax / radius;
        s = mul(x / ax, std::conj(y)) / radius;
      }
      if (i > il) {
        at(i, i - 1) = c * x + mul(s, y);
        at(i + 1, i - 1) = 0.0;
      }
      const cdouble ms = -std::conj(s), sc = std::conj(s), mss = -s;
      for (Index col = i == il ? il : i; col <= iu; ++col) {
        cdouble* e = a + col * m + i;
        const cdouble u = e[0], v = e[1];
        e[0] = c * u + mul(s, v);
        e[1] = mul(ms, u) + c * v;
      }
      cdouble* ci = a + i * m;
      cdouble* cj = ci + m;
      for (Index row = il, last = std::min(i + 2, iu); row <= last; ++row) {
        const cdouble u = ci[row], v = cj[row];
        ci[row] = c * u + mul(sc, v);
        cj[row] = mul(mss, u) + c * v;
      }
    }
  }
  eigenvalues = h.diagonal();
  return true;
}

// Largest |eigenvalue| of one SCC's dense diagonal block: Householder reduction to Hessenberg
// form, then the QR sweeps above (Eigen's ComplexEigenSolver if they do not converge).
double block_radius(Index m, const std::vector<int>& local, const std::vector<DrawnEntry>& entries,
                    const std::vector<int>& members) {
  Eigen::MatrixXcd block = Eigen::MatrixXcd::Zero(m, m);
  for (int k : members) block(local[entries[k].row], local[entries[k].col]) = entries[k].value;
  Eigen::MatrixXcd h = Eigen::HessenbergDecomposition<Eigen::MatrixXcd>(block).matrixH();
  Eigen::VectorXcd eigenvalues;
  if (!hessenberg_eigenvalues(h, eigenvalues)) {
    eigenvalues = Eigen::ComplexEigenSolver<Eigen::MatrixXcd>(block, false).eigenvalues();
  }
  return eigenvalues.cwiseAbs().maxCoeff();
}

double radius_by_components(int n, const std::vector<DrawnEntry>& entries) {
  // Adjacency by source row.
  std::vector<int> start(n + 1, 0), target(entries.size());
  for (const auto& e : entries) ++start[e.row + 1];
  for (int i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (const auto& e : entries) target[fill[e.row]++] = e.col;

  int num = 0;
  const std::vector<int> comp = strongly_connected_components(n, start, target, &num);
  std::vector<std::vector<int>> nodes(num), members(num);
  for (int i = 0; i < n; ++i) nodes[comp[i]].push_back(i);
  for (size_t k = 0; k < entries.size(); ++k) {
    // Only entries inside one component belong to a diagonal block.
    if (comp[entries[k].row] == comp[entries[k].col]) members[comp[entries[k].row]].push_back(k);
  }
  std::vector<int> local(n, 0);
  double radius = 0.0;
  for (int c = 0; c < num; ++c) {
    if (members[c].empty()) continue;  // a singleton without a self loop: eigenvalue 0
    if (nodes[c].size() == 1) {
      radius = std::max(radius, std::abs(entries[members[c][0]].value));
      continue;
    }
    for (size_t q = 0; q < nodes[c].size(); ++q) local[nodes[c][q]] = static_cast<int>(q);
    radius = std::max(
        radius, block_radius(static_cast<Index>(nodes[c].size()), local, entries, members[c]));
  }
  return radius;
}

cdouble draw_value(Rng& rng, bool complex) {
  const double re = rng.uniform(-1.0, 1.0);
  const double im = complex ? rng.uniform(-1.0, 1.0) : 0.0;
  return {re, im};
}

// Each entry of a rows×cols matrix is non-zero with probability p (row-major draw order).
void draw_sparse(int rows, int cols, double p, bool complex, Rng& rng,
                 std::vector<DrawnEntry>& out) {
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      if (rng.uniform() < p) out.push_back({i, j, draw_value(rng, complex)});
    }
  }
}

std::vector<SparseEntry> to_float(const std::vector<DrawnEntry>& drawn, double scale) {
  std::vector<SparseEntry> out;
  out.reserve(drawn.size());
  for (const auto& e : drawn) out.push_back({e.row, e.col, cfloat(e.value * scale)});
  return out;
}

// γ = |γ|·e^{iφ} rounded to float, keeping |1−γ| < 1 after rounding: when rounding lands on
// or outside the unit circle around 1, the imaginary part steps towards 0 by one ulp at a time.
cfloat stable_gamma(double magnitude, double phase) {
  cfloat g(static_cast<float>(magnitude * std::cos(phase)),
           static_cast<float>(magnitude * std::sin(phase)));
  while (std::norm(1.0 - cdouble(g)) >= 1.0 && g.imag() > 0.0f) {
    g.imag(std::nextafter(g.imag(), 0.0f));
  }
  return g;
}

Status check_entries(const char* name, int rows, int cols, std::vector<SparseEntry>& entries) {
  for (const auto& e : entries) {
    if (e.row < 0 || e.row >= rows || e.col < 0 || e.col >= cols) {
      return Status::InvalidArgument(std::string(name) + ": index (" + std::to_string(e.row) +
                                     ", " + std::to_string(e.col) + ") out of range");
    }
  }
  std::sort(entries.begin(), entries.end(), [](const SparseEntry& a, const SparseEntry& b) {
    return row_major_less(a.row, a.col, b.row, b.col);
  });
  for (size_t k = 1; k < entries.size(); ++k) {
    if (entries[k].row == entries[k - 1].row && entries[k].col == entries[k - 1].col) {
      return Status::InvalidArgument(std::string(name) + ": index (" +
                                     std::to_string(entries[k].row) + ", " +
                                     std::to_string(entries[k].col) + ") repeated");
    }
  }
  return Status::Ok();
}

// Column-compressed (by target) copy of a row-major sorted entry list; sources stay ascending
// within each target, so the sums run in a fixed order.
void compress_by_target(int cols, const std::vector<SparseEntry>& entries,
                        std::vector<int32_t>& start, std::vector<int32_t>& src,
                        std::vector<float>& re, std::vector<float>& im) {
  start.assign(cols + 1, 0);
  for (const auto& e : entries) ++start[e.col + 1];
  for (int j = 0; j < cols; ++j) start[j + 1] += start[j];
  src.resize(entries.size());
  re.resize(entries.size());
  im.resize(entries.size());
  std::vector<int32_t> fill(start.begin(), start.end() - 1);
  for (const auto& e : entries) {
    const int32_t k = fill[e.col]++;
    src[k] = e.row;
    re[k] = e.value.real();
    im[k] = e.value.imag();
  }
}

}  // namespace

cfloat phase_amplitude_tanh(cfloat x) {
  const float m = std::abs(x);
  if (m == 0.0f) return {0.0f, 0.0f};
  return x * (std::tanh(m) / m);
}

double spectral_radius(int n, const std::vector<SparseEntry>& entries) {
  std::vector<DrawnEntry> drawn;
  drawn.reserve(entries.size());
  for (const auto& e : entries) drawn.push_back({e.row, e.col, cdouble(e.value)});
  return radius_by_components(n, drawn);
}

Reservoir Reservoir::create(int n, int n_in, bool complex, Rng& rng, bool zero_bias,
                            const ReservoirKnobs& knobs) {
  assert(n >= 1 && n_in >= 0);
  const double p = std::pow(static_cast<double>(n), -0.9);

  std::vector<DrawnEntry> w_in;
  draw_sparse(n_in, n, p, complex, rng, w_in);
  // Dead-input guard: an input with no non-zero gets one uniformly chosen column.
  std::vector<char> alive(n_in, 0);
  for (const auto& e : w_in) alive[e.row] = 1;
  for (int i = 0; i < n_in; ++i) {
    if (alive[i]) continue;
    const auto col = static_cast<int32_t>(rng.below(static_cast<uint64_t>(n)));
    w_in.push_back({i, col, draw_value(rng, complex)});
  }
  std::sort(w_in.begin(), w_in.end(), [](const DrawnEntry& a, const DrawnEntry& b) {
    return row_major_less(a.row, a.col, b.row, b.col);
  });

  std::vector<DrawnEntry> w_rc;
  draw_sparse(n, n, p, complex, rng, w_rc);
  const double radius = radius_by_components(n, w_rc);
  const double rc_scale = radius > 0.0 ? knobs.radius / radius : 1.0;

  const double in_scale = 1.0 / (1.0 + n_in);
  std::vector<cfloat> b(n, cfloat(0.0f, 0.0f));
  for (int j = 0; j < n; ++j) {
    if (rng.uniform() < p) b[j] = cfloat(draw_value(rng, complex) * in_scale);
  }
  if (zero_bias) std::fill(b.begin(), b.end(), cfloat(0.0f, 0.0f));

  std::vector<cfloat> gamma(n);
  for (int j = 0; j < n; ++j) {
    const double magnitude = knobs.leak * (1.0 - rng.uniform());  // (0, leak]
    if (complex) {
      // [0, phase·arccos(|γ|/2))
      const double phase = rng.uniform() * (knobs.phase * std::acos(magnitude / 2.0));
      gamma[j] = stable_gamma(magnitude, phase);
    } else {
      gamma[j] = cfloat(static_cast<float>(magnitude), 0.0f);
    }
  }

  Reservoir r;
  r.n_ = n;
  r.n_in_ = n_in;
  r.complex_ = complex;
  r.w_in_ = to_float(w_in, in_scale);
  r.w_rc_ = to_float(w_rc, rc_scale);
  r.b_ = std::move(b);
  r.gamma_ = std::move(gamma);
  r.build_columns();
  return r;
}

Result<Reservoir> Reservoir::from_parameters(int n, int n_in, bool complex,
                                             std::vector<SparseEntry> w_in,
                                             std::vector<SparseEntry> w_rc, std::vector<cfloat> b,
                                             std::vector<cfloat> gamma) {
  if (n < 1 || n_in < 0) {
    return Status::InvalidArgument("reservoir needs n >= 1 and n_in >= 0");
  }
  if (static_cast<int>(b.size()) != n || static_cast<int>(gamma.size()) != n) {
    return Status::InvalidArgument("reservoir b and gamma must have n = " + std::to_string(n) +
                                   " entries");
  }
  Status s = check_entries("w_in", n_in, n, w_in);
  if (!s.ok()) return s;
  s = check_entries("w_rc", n, n, w_rc);
  if (!s.ok()) return s;
  Reservoir r;
  r.n_ = n;
  r.n_in_ = n_in;
  r.complex_ = complex;
  r.w_in_ = std::move(w_in);
  r.w_rc_ = std::move(w_rc);
  r.b_ = std::move(b);
  r.gamma_ = std::move(gamma);
  r.build_columns();
  return r;
}

void Reservoir::build_columns() {
  compress_by_target(n_, w_in_, in_start_, in_src_, in_re_, in_im_);
  compress_by_target(n_, w_rc_, rc_start_, rc_src_, rc_re_, rc_im_);
  b_re_.resize(n_);
  b_im_.resize(n_);
  g_re_.resize(n_);
  g_im_.resize(n_);
  for (int j = 0; j < n_; ++j) {
    b_re_[j] = b_[j].real();
    b_im_[j] = b_[j].imag();
    g_re_[j] = gamma_[j].real();
    g_im_[j] = gamma_[j].imag();
  }
}

}  // namespace phri
