#include "phri/reservoir.h"

#include <gtest/gtest.h>

#include "engine/dense_reference.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

namespace phri {
namespace {

using cdouble = std::complex<double>;

using testing::dense;
using testing::dense_radius;
using testing::random_entries;

bool same_weights(const Reservoir& a, const Reservoir& b) {
  auto same = [](const std::vector<SparseEntry>& x, const std::vector<SparseEntry>& y) {
    if (x.size() != y.size()) return false;
    for (size_t k = 0; k < x.size(); ++k) {
      if (x[k].row != y[k].row || x[k].col != y[k].col || x[k].value != y[k].value) return false;
    }
    return true;
  };
  return same(a.w_in(), b.w_in()) && same(a.w_rc(), b.w_rc()) && a.bias() == b.bias() &&
         a.gamma() == b.gamma();
}

TEST(Reservoir, SparsityNearNPowMinus09) {
  const int n = 200, n_in = 3;
  const double p = std::pow(n, -0.9);
  double rc = 0, in = 0, b = 0;
  const int seeds = 20;
  for (int seed = 0; seed < seeds; ++seed) {
    Rng rng(seed);
    const Reservoir r = Reservoir::create(n, n_in, seed % 2 == 0, rng);
    rc += r.w_rc().size();
    in += r.w_in().size();
    for (const cfloat& v : r.bias()) b += v != cfloat(0, 0);
  }
  // Binomial counts: w_rc has seeds·n² = 8e5 trials (sd of the fraction ≈ 1.2% of p);
  // w_in and b have few trials, so a looser bound (the guard adds at most one per input).
  EXPECT_NEAR(rc / (seeds * double(n) * n), p, 0.05 * p);
  EXPECT_NEAR(in / (seeds * double(n) * n_in), p, 0.25 * p);
  EXPECT_NEAR(b / (seeds * double(n)), p, 0.25 * p);
}

TEST(Reservoir, EntriesSortedRowMajorAndInRange) {
  Rng rng(3);
  const Reservoir r = Reservoir::create(300, 2, true, rng);
  auto check = [](const std::vector<SparseEntry>& e, int rows, int cols) {
    for (size_t k = 0; k < e.size(); ++k) {
      ASSERT_GE(e[k].row, 0);
      ASSERT_LT(e[k].row, rows);
      ASSERT_GE(e[k].col, 0);
      ASSERT_LT(e[k].col, cols);
      ASSERT_NE(e[k].value, cfloat(0, 0));
      if (k > 0) {
        ASSERT_TRUE(e[k - 1].row < e[k].row ||
                    (e[k - 1].row == e[k].row && e[k - 1].col < e[k].col));
      }
    }
  };
  check(r.w_in(), 2, 300);
  check(r.w_rc(), 300, 300);
}

// The documented draw order (reservoir.h) replayed up to w_rc, unscaled, in double.
struct RawDraw {
  std::vector<std::tuple<int, int, cdouble>> w_in, w_rc;
  int guarded = 0;
};

RawDraw replay_draw(int n, int n_in, bool complex, uint64_t seed) {
  const double p = std::pow(n, -0.9);
  Rng rng(seed);
  RawDraw d;
  auto value = [&] {
    const double re = rng.uniform(-1.0, 1.0);
    return cdouble(re, complex ? rng.uniform(-1.0, 1.0) : 0.0);
  };
  std::vector<bool> alive(n_in, false);
  for (int i = 0; i < n_in; ++i) {
    for (int j = 0; j < n; ++j) {
      if (rng.uniform() < p) {
        d.w_in.emplace_back(i, j, value());
        alive[i] = true;
      }
    }
  }
  for (int i = 0; i < n_in; ++i) {
    if (alive[i]) continue;
    const int col = static_cast<int>(rng.below(n));
    d.w_in.emplace_back(i, col, value());
    ++d.guarded;
  }
  std::sort(d.w_in.begin(), d.w_in.end(), [](const auto& a, const auto& b) {
    return std::make_pair(std::get<0>(a), std::get<1>(a)) <
           std::make_pair(std::get<0>(b), std::get<1>(b));
  });
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (rng.uniform() < p) d.w_rc.emplace_back(i, j, value());
    }
  }
  return d;
}

TEST(Reservoir, DeadInputGuardGivesEveryInputAColumn) {
  // n = 50: p = 50^-0.9 ≈ 0.030, so an input row is empty with probability (1 − p)^50 ≈ 0.22
  // and about 14 of 64 rows need the guard. Every row must still have a non-zero, and the
  // guarded entries are exactly the documented draws (column below(n), then the value).
  for (bool complex : {false, true}) {
    Rng rng(11);
    const Reservoir r = Reservoir::create(50, 64, complex, rng);
    const RawDraw raw = replay_draw(50, 64, complex, 11);
    EXPECT_GT(raw.guarded, 5);
    std::set<int> rows;
    for (const auto& e : r.w_in()) rows.insert(e.row);
    EXPECT_EQ(rows.size(), 64u);
    ASSERT_EQ(r.w_in().size(), raw.w_in.size());
    for (size_t k = 0; k < raw.w_in.size(); ++k) {
      EXPECT_EQ(r.w_in()[k].row, std::get<0>(raw.w_in[k]));
      EXPECT_EQ(r.w_in()[k].col, std::get<1>(raw.w_in[k]));
      EXPECT_EQ(r.w_in()[k].value, cfloat(std::get<2>(raw.w_in[k]) * (1.0 / 65.0)));
    }
  }
}

TEST(Reservoir, SpectralRadiusIs09AgainstDenseSolve) {
  // Small sizes here; reservoir_slow_test.cc checks N = 200 and N = 1000.
  for (bool complex : {false, true}) {
    Rng rng(1);
    const Reservoir r = Reservoir::create(80, 3, complex, rng);
    EXPECT_NEAR(dense_radius(80, r.w_rc()), 0.9, 0.9e-6) << "complex " << complex;
  }
}

TEST(Reservoir, ComponentRadiusEqualsDenseRadius) {
  for (int seed = 0; seed < 4; ++seed) {
    Rng rng(200 + seed);
    const int n = 60;
    const double p = 3.0 / n;  // mean degree 3: a giant component and small ones
    const std::vector<SparseEntry> entries = random_entries(rng, n, p, seed % 2 == 1);
    const double expected = dense_radius(n, entries);
    EXPECT_NEAR(spectral_radius(n, entries), expected, 1e-9 * std::max(1.0, expected));
  }
}

TEST(Reservoir, SpectralRadiusOfSmallCases) {
  // A 3-cycle with weights 1, 2, 4: eigenvalues are the cube roots of 8, radius 2.
  EXPECT_NEAR(spectral_radius(3, {{0, 1, 1.0f}, {1, 2, 2.0f}, {2, 0, 4.0f}}), 2.0, 1e-12);
  // Strictly triangular: nilpotent, radius 0 however large the entries.
  EXPECT_EQ(spectral_radius(3, {{0, 1, 5.0f}, {0, 2, 7.0f}, {1, 2, 3.0f}}), 0.0);
  // A self loop is a singleton component with eigenvalue W[i,i].
  EXPECT_NEAR(spectral_radius(2, {{1, 1, cfloat(0.0f, -3.0f)}, {0, 1, 9.0f}}), 3.0, 1e-12);
}

TEST(Reservoir, WrcIsTheRawDrawScaledToRadius09) {
  for (bool complex : {false, true}) {
    Rng rng(31);
    const Reservoir r = Reservoir::create(100, 2, complex, rng);
    const RawDraw raw = replay_draw(100, 2, complex, 31);
    std::vector<SparseEntry> unscaled;
    for (const auto& [i, j, v] : raw.w_rc) unscaled.push_back({i, j, cfloat(v)});
    const double scale = 0.9 / dense_radius(100, unscaled);
    ASSERT_EQ(r.w_rc().size(), raw.w_rc.size());
    for (size_t k = 0; k < raw.w_rc.size(); ++k) {
      EXPECT_EQ(r.w_rc()[k].row, std::get<0>(raw.w_rc[k]));
      EXPECT_EQ(r.w_rc()[k].col, std::get<1>(raw.w_rc[k]));
      const cdouble expected = std::get<2>(raw.w_rc[k]) * scale;
      EXPECT_NEAR(r.w_rc()[k].value.real(), expected.real(), 1e-6);
      EXPECT_NEAR(r.w_rc()[k].value.imag(), expected.imag(), 1e-6);
    }
  }
}

TEST(Reservoir, ZeroRadiusIsLeftAlone) {
  // n = 3 (p = 3^-0.9 ≈ 0.37): find seeds whose w_rc is nilpotent (no cycle, no self loop,
  // e.g. strictly triangular); its radius is 0 and the raw values must stay as drawn.
  int found = 0;
  for (int seed = 0; seed < 400 && found < 3; ++seed) {
    const RawDraw raw = replay_draw(3, 1, true, seed);
    std::vector<SparseEntry> unscaled;
    for (const auto& [i, j, v] : raw.w_rc) unscaled.push_back({i, j, cfloat(v)});
    if (raw.w_rc.empty() || spectral_radius(3, unscaled) != 0.0) continue;
    ++found;
    Rng rng(seed);
    const Reservoir r = Reservoir::create(3, 1, true, rng);
    ASSERT_EQ(r.w_rc().size(), raw.w_rc.size());
    for (size_t k = 0; k < raw.w_rc.size(); ++k) {
      EXPECT_EQ(r.w_rc()[k].value, cfloat(std::get<2>(raw.w_rc[k])));
    }
  }
  EXPECT_EQ(found, 3);
}

TEST(Reservoir, InputAndBiasDividedByOnePlusNin) {
  // Replaying the draw order: the first non-zero of w_in is at the first uniform below p, and its
  // value is the next uniform(-1,1), divided by 1 + n_in.
  for (int n_in : {1, 3, 7}) {
    const int n = 100;
    const double p = std::pow(n, -0.9);
    Rng replay(5);
    int first = 0;
    while (replay.uniform() >= p) ++first;
    const double v = replay.uniform(-1.0, 1.0);
    Rng rng(5);
    const Reservoir r = Reservoir::create(n, n_in, false, rng);
    ASSERT_FALSE(r.w_in().empty());
    EXPECT_EQ(r.w_in()[0].row, first / n);
    EXPECT_EQ(r.w_in()[0].col, first % n);
    EXPECT_FLOAT_EQ(r.w_in()[0].value.real(), float(v / (1 + n_in)));
    // Bounds: |re|, |im| ≤ 1/(1+n_in) for every entry of w_in and b.
    Rng rc(6);
    const Reservoir c = Reservoir::create(n, n_in, true, rc);
    const float bound = 1.0f / (1 + n_in);
    for (const auto& e : c.w_in()) {
      EXPECT_LE(std::abs(e.value.real()), bound);
      EXPECT_LE(std::abs(e.value.imag()), bound);
    }
    for (const cfloat& b : c.bias()) {
      EXPECT_LE(std::abs(b.real()), bound);
      EXPECT_LE(std::abs(b.imag()), bound);
    }
  }
}

TEST(Reservoir, LeakStableAndPhaseBounded) {
  // 600 seeds × 40 neurons: 24,000 leaks of each kind, small reservoirs to keep it quick.
  for (int seed = 0; seed < 600; ++seed) {
    for (bool complex : {false, true}) {
      Rng rng(seed);
      const Reservoir r = Reservoir::create(40, 2, complex, rng);
      for (const cfloat& g : r.gamma()) {
        const cdouble gd(g);
        const double magnitude = std::abs(gd);
        ASSERT_GT(magnitude, 0.0);
        ASSERT_LE(magnitude, 1.0 + 1e-7);
        ASSERT_LT(std::abs(1.0 - gd), 1.0) << "seed " << seed;
        if (complex) {
          const double phase = std::arg(gd);
          ASSERT_GE(phase, 0.0);
          ASSERT_LT(phase, std::acos(magnitude / 2.0) + 1e-6);
        } else {
          ASSERT_EQ(g.imag(), 0.0f);
        }
      }
    }
  }
}

TEST(Reservoir, PhaseAmplitudeTanh) {
  EXPECT_EQ(phase_amplitude_tanh(cfloat(0, 0)), cfloat(0, 0));
  const cfloat x(3.0f, -4.0f);  // |x| = 5
  const cfloat y = phase_amplitude_tanh(x);
  EXPECT_NEAR(std::abs(y), std::tanh(5.0), 1e-6);
  EXPECT_NEAR(std::arg(y), std::arg(x), 1e-6);
  // On the real axis it is the ordinary tanh, odd.
  EXPECT_NEAR(phase_amplitude_tanh(cfloat(-0.7f, 0)).real(), std::tanh(-0.7), 1e-7);
  EXPECT_EQ(phase_amplitude_tanh(cfloat(-0.7f, 0)).imag(), 0.0f);
}

// The update written out densely in double: h ← (1-γ)⊙h + γ⊙act(w_inᵀu + w_rcᵀh + b).
Eigen::VectorXcd reference_step(const Reservoir& r, const Eigen::VectorXcd& h,
                                const Eigen::VectorXd& u) {
  const Eigen::MatrixXcd w_in = dense(r.input_dim(), r.size(), r.w_in());
  const Eigen::MatrixXcd w_rc = dense(r.size(), r.size(), r.w_rc());
  Eigen::VectorXcd x = w_in.transpose() * u.cast<cdouble>() + w_rc.transpose() * h;
  Eigen::VectorXcd out(r.size());
  for (int j = 0; j < r.size(); ++j) {
    x(j) += cdouble(r.bias()[j]);
    const cdouble g(r.gamma()[j]);
    cdouble a;
    if (r.is_complex()) {
      a = std::abs(x(j)) == 0.0 ? 0.0 : x(j) * (std::tanh(std::abs(x(j))) / std::abs(x(j)));
    } else {
      a = std::tanh(x(j).real());
    }
    out(j) = (1.0 - g) * h(j) + g * a;
  }
  return out;
}

TEST(Reservoir, StepMatchesTheEquation) {
  for (bool complex : {false, true}) {
    Rng rng(21);
    const Reservoir r = Reservoir::create(120, 3, complex, rng);
    ReservoirState state;
    state.reset(1, 120);
    Eigen::VectorXcd h = Eigen::VectorXcd::Zero(120);
    Rng inputs(4);
    for (int t = 0; t < 30; ++t) {
      MatrixF u(1, 3);
      for (int i = 0; i < 3; ++i) u(0, i) = float(inputs.uniform(-1, 1) * 3);
      h = reference_step(r, h, u.row(0).transpose().cast<double>());
      r.step(u, state);
      for (int j = 0; j < 120; ++j) {
        ASSERT_NEAR(state.at(0, j).real(), h(j).real(), 2e-5) << "t " << t;
        ASSERT_NEAR(state.at(0, j).imag(), h(j).imag(), 2e-5) << "t " << t;
        if (!complex) {
          ASSERT_EQ(state.at(0, j).imag(), 0.0f);
        }
      }
    }
  }
}

TEST(Reservoir, OnlyRealPartLeaves) {
  Rng rng(8);
  const Reservoir r = Reservoir::create(64, 2, true, rng);
  ReservoirState state;
  state.reset(3, 64);
  MatrixF u = MatrixF::Constant(3, 2, 0.5f);
  for (int t = 0; t < 5; ++t) r.step(u, state);
  MatrixF out;
  Reservoir::real_part(state, out);
  ASSERT_EQ(out.rows(), 3);
  ASSERT_EQ(out.cols(), 64);
  bool some_imag = false;
  for (int b = 0; b < 3; ++b) {
    for (int j = 0; j < 64; ++j) {
      EXPECT_EQ(out(b, j), state.at(b, j).real());
      some_imag = some_imag || state.at(b, j).imag() != 0.0f;
    }
  }
  EXPECT_TRUE(some_imag);  // the imaginary part is there, it just does not leave
}

TEST(Reservoir, StepOnlyReadsTheOldPlanes) {
  // The feature layers keep a view of Re h_{t-1} for their backward, which may run while the
  // reservoir steps: the step must leave that memory as it was.
  for (bool complex : {false, true}) {
    Rng rng(12);
    const Reservoir r = Reservoir::create(100, 3, complex, rng);
    ReservoirState state;
    state.reset(4, 100);
    const MatrixF u = MatrixF::Constant(4, 3, 0.7f);
    r.step(u, state);
    const float* old_re = state.re.data();
    const MatrixF before = state.re;
    const Matrix<cfloat> h_before = state.h();
    r.step(u, state);
    EXPECT_EQ(Eigen::Map<const MatrixF>(old_re, before.rows(), before.cols()), before);
    EXPECT_NE(state.h(), h_before);  // and the state did move on
  }
}

TEST(Reservoir, BatchEqualsSingleRows) {
  for (bool complex : {false, true}) {
    Rng rng(9);
    const Reservoir r = Reservoir::create(200, 3, complex, rng);
    const int batch = 5;
    ReservoirState all;
    all.reset(batch, 200);
    std::vector<ReservoirState> single(batch);
    for (auto& s : single) s.reset(1, 200);
    Rng inputs(2);
    for (int t = 0; t < 20; ++t) {
      MatrixF u(batch, 3);
      for (int b = 0; b < batch; ++b) {
        for (int i = 0; i < 3; ++i) u(b, i) = float(inputs.uniform(-1, 1));
      }
      r.step(u, all);
      for (int b = 0; b < batch; ++b) {
        MatrixF ub = u.row(b);
        r.step(ub, single[b]);
        for (int j = 0; j < 200; ++j) ASSERT_EQ(all.at(b, j), single[b].at(0, j));
      }
    }
  }
}

TEST(Reservoir, ResetGivesZeros) {
  ReservoirState s;
  s.reset(4, 10);
  EXPECT_EQ(s.h().rows(), 4);
  EXPECT_EQ(s.h().cols(), 10);
  EXPECT_EQ(s.h().cwiseAbs().maxCoeff(), 0.0f);
}

TEST(Reservoir, SameSeedSameWeightsDifferentSeedsDiffer) {
  for (bool complex : {false, true}) {
    Rng a(77), b(77), c(78);
    const Reservoir ra = Reservoir::create(200, 3, complex, a);
    const Reservoir rb = Reservoir::create(200, 3, complex, b);
    const Reservoir rc = Reservoir::create(200, 3, complex, c);
    EXPECT_TRUE(same_weights(ra, rb));
    EXPECT_FALSE(same_weights(ra, rc));
    // The generator is left in the same place too, so what follows is also reproducible.
    EXPECT_EQ(a.next(), b.next());
  }
}

TEST(Reservoir, ZeroBiasKeepsEveryOtherParameter) {
  Rng a(5), b(5);
  const Reservoir with = Reservoir::create(200, 2, true, a);
  const Reservoir without = Reservoir::create(200, 2, true, b, /*zero_bias=*/true);
  for (const cfloat& v : without.bias()) EXPECT_EQ(v, cfloat(0, 0));
  EXPECT_EQ(with.gamma(), without.gamma());
  EXPECT_EQ(with.w_rc().size(), without.w_rc().size());
}

TEST(Reservoir, FromParametersRoundTrip) {
  Rng rng(12);
  const Reservoir r = Reservoir::create(150, 2, true, rng);
  std::vector<SparseEntry> w_rc(r.w_rc().rbegin(), r.w_rc().rend());  // any order
  auto loaded = Reservoir::from_parameters(150, 2, true, r.w_in(), w_rc, r.bias(), r.gamma());
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_TRUE(same_weights(r, *loaded));
  ReservoirState s1, s2;
  s1.reset(2, 150);
  s2.reset(2, 150);
  MatrixF u = MatrixF::Constant(2, 2, 0.3f);
  for (int t = 0; t < 4; ++t) {
    r.step(u, s1);
    loaded->step(u, s2);
  }
  EXPECT_EQ(s1.h(), s2.h());

  auto bad = Reservoir::from_parameters(150, 2, true, {{2, 0, 1.0f}}, {}, r.bias(), r.gamma());
  EXPECT_FALSE(bad.ok());
  auto dup = Reservoir::from_parameters(150, 2, true, {}, {{1, 1, 1.0f}, {1, 1, 2.0f}}, r.bias(),
                                        r.gamma());
  EXPECT_FALSE(dup.ok());
  auto size = Reservoir::from_parameters(150, 2, true, {}, {}, {}, r.gamma());
  EXPECT_FALSE(size.ok());
}

}  // namespace
}  // namespace phri
