#include "phri/student_t.h"

#include <algorithm>
#include <cmath>

#include "phri/normal.h"

namespace phri {
namespace {

constexpr double kHalfLog2Pi = 0.91893853320467274178;  // ½·ln(2π)
constexpr double kLogPi = 1.14472988584940017414;       // ln π
// Both asymptotic series below are used from this argument on (terms to x⁻¹³ / x⁻¹⁴ are
// then below 1e-15).
constexpr double kAsymptotic = 10.0;

}  // namespace

double dof_from_raw(double raw) {
  return softplus(raw) + 1.0;
}

double log_gamma(double x) {
  // Γ(x) = Γ(x+n)/(x(x+1)…(x+n−1)), then Stirling's series at x+n ≥ 10.
  double product = 1.0;
  while (x < kAsymptotic) {
    product *= x;
    x += 1.0;
  }
  const double inv = 1.0 / x, inv2 = inv * inv;
  const double series =
      inv *
      (1.0 / 12 +
       inv2 * (-1.0 / 360 +
               inv2 * (1.0 / 1260 +
                       inv2 * (-1.0 / 1680 + inv2 * (1.0 / 1188 + inv2 * (-691.0 / 360360 +
                                                                          inv2 * (1.0 / 156)))))));
  return (x - 0.5) * std::log(x) - x + kHalfLog2Pi + series - std::log(product);
}

double digamma(double x) {
  // ψ(x) = ψ(x+n) − Σ_{k<n} 1/(x+k), then the asymptotic series at x+n ≥ 10.
  double shift = 0.0;
  while (x < kAsymptotic) {
    shift += 1.0 / x;
    x += 1.0;
  }
  const double inv = 1.0 / x, inv2 = inv * inv;
  const double series =
      inv2 *
      (1.0 / 12 +
       inv2 * (-1.0 / 120 +
               inv2 * (1.0 / 252 +
                       inv2 * (-1.0 / 240 +
                               inv2 * (1.0 / 132 + inv2 * (-691.0 / 32760 + inv2 * (1.0 / 12)))))));
  return std::log(x) - 0.5 * inv - series - shift;
}

namespace {

// The head functions work on rows in chunks of kLanes elements held in fixed-size double
// arrays: Eigen vectorizes every expression below (exp, log and division only), and nothing is
// allocated.
constexpr int kLanes = 16;
using Lanes = Eigen::Array<double, kLanes, 1>;

// log(1 + t) for t > −1 from log alone (Eigen has no vectorized double log1p): the correction
// term restores the digits that rounding 1 + t lost.
Lanes log1p_lanes(const Lanes& t) {
  const Lanes u = 1.0 + t;
  return u.log() - ((u - 1.0) - t) / u;
}

Lanes softplus_lanes(const Lanes& x) {
  return x.max(0.0) + log1p_lanes((-x.abs()).exp());
}

Lanes sigmoid_lanes(const Lanes& x) {
  return 1.0 / (1.0 + (-x).exp());
}

// For a ≥ ½ the recurrences below shift a by a fixed 6 (no data-dependent loop), after which
// the asymptotic series' first omitted terms are below 5e-14.
constexpr double kShift = 6.0;

// Stirling's series without its constant: S(x) = (x − ½)·ln x − x + Σ B₂ₖ/(2k(2k−1)x^(2k−1)).
Lanes stirling(const Lanes& x, const Lanes& log_x) {
  const Lanes inv = x.inverse(), inv2 = inv * inv;
  const Lanes series =
      inv *
      (1.0 / 12 +
       inv2 * (-1.0 / 360 +
               inv2 * (1.0 / 1260 +
                       inv2 * (-1.0 / 1680 + inv2 * (1.0 / 1188 + inv2 * (-691.0 / 360360 +
                                                                          inv2 * (1.0 / 156)))))));
  return (x - 0.5) * log_x - x + series;
}

// ψ(x) − ln x + 1/(2x) for large x: −Σ B₂ₖ/(2k·x^(2k)).
Lanes digamma_tail(const Lanes& x) {
  const Lanes inv2 = x.inverse().square();
  return -inv2 *
         (1.0 / 12 +
          inv2 * (-1.0 / 120 +
                  inv2 * (1.0 / 252 +
                          inv2 * (-1.0 / 240 + inv2 * (1.0 / 132 + inv2 * (-691.0 / 32760 +
                                                                           inv2 * (1.0 / 12)))))));
}

// lnΓ(a + ½) − lnΓ(a) for a ≥ ½, via Γ(a) = Γ(a + 6)/(a(a+1)…(a+5)).
Lanes log_gamma_half_step(const Lanes& a) {
  Lanes pa = a, pb = a + 0.5;
  for (int k = 1; k < static_cast<int>(kShift); ++k) {
    pa *= a + k;
    pb *= a + (k + 0.5);
  }
  const Lanes xa = a + kShift, xb = a + (kShift + 0.5);
  return stirling(xb, xb.log()) - stirling(xa, xa.log()) - (pb / pa).log();
}

// ψ(a + ½) − ψ(a) for a ≥ ½, via ψ(a) = ψ(a + 6) − Σ_{k<6} 1/(a + k).
Lanes digamma_half_step(const Lanes& a) {
  Lanes shift = Lanes::Zero();
  for (int k = 0; k < static_cast<int>(kShift); ++k)
    shift += 0.5 / ((a + k) * (a + (k + 0.5)));  // 1/(a+k) − 1/(a+k+½)
  const Lanes xa = a + kShift, xb = a + (kShift + 0.5);
  return (xb / xa).log() - 0.5 / xb + 0.5 / xa + digamma_tail(xb) - digamma_tail(xa) + shift;
}

// One chunk of one row: columns [j, j + len) of the loc, raw scale and raw dof blocks and of
// x, in double; lanes past len hold harmless padding (loc = x = raw = 0).
struct Chunk {
  Lanes loc, raw_scale, raw_dof, x;
  template <typename T>
  Chunk(const Eigen::Ref<const Matrix<T>>& head, const Eigen::Ref<const Matrix<T>>& obs, Index b,
        Index j, Index len) {
    const Index d = obs.cols();
    loc.setZero();
    raw_scale.setZero();
    raw_dof.setZero();
    x.setZero();
    for (Index l = 0; l < len; ++l) {
      loc[l] = head(b, j + l);
      raw_scale[l] = head(b, d + j + l);
      raw_dof[l] = head(b, 2 * d + j + l);
      x[l] = obs(b, j + l);
    }
  }
};

// What the log-density and its gradient share for one chunk: σ, ν, z, z² and ln(1 + z²/ν).
struct Terms {
  Lanes sigma, nu, z, z2, log1p_z2;
  explicit Terms(const Chunk& c)
      : sigma(softplus_lanes(c.raw_scale) + kMinScale),
        nu(softplus_lanes(c.raw_dof) + 1.0),
        z((c.x - c.loc) / sigma),
        z2(z.square()),
        log1p_z2(log1p_lanes(z2 / nu)) {}
};

// ln StudentT of every lane.
Lanes log_density(const Terms& t) {
  return log_gamma_half_step(0.5 * t.nu) - 0.5 * (t.nu.log() + kLogPi) - t.sigma.log() -
         0.5 * (t.nu + 1.0) * t.log1p_z2;
}

// dhead += w·∂ln p/∂head for the chunk's columns [j, j + len) of row b; dx −= the same for loc
// when given.
template <typename T>
void add_gradient(const Chunk& c, const Terms& t, double w, Index b, Index j, Index len,
                  Eigen::Ref<Matrix<T>>& dhead, Eigen::Ref<Matrix<T>>* dx) {
  const Index d = dhead.cols() / 3;
  const Lanes q = t.nu + t.z2;
  const Lanes d_loc = (t.nu + 1.0) * t.z / (t.sigma * q);
  const Lanes d_raw_scale = ((t.nu + 1.0) * t.z2 / q - 1.0) / t.sigma * sigmoid_lanes(c.raw_scale);
  const Lanes d_nu = 0.5 * digamma_half_step(0.5 * t.nu) - 0.5 / t.nu - 0.5 * t.log1p_z2 +
                     0.5 * (t.nu + 1.0) * t.z2 / (t.nu * q);
  const Lanes d_raw_dof = d_nu * sigmoid_lanes(c.raw_dof);
  for (Index l = 0; l < len; ++l) {
    dhead(b, j + l) += T(w * d_loc[l]);
    dhead(b, d + j + l) += T(w * d_raw_scale[l]);
    dhead(b, 2 * d + j + l) += T(w * d_raw_dof[l]);
    if (dx) (*dx)(b, j + l) -= T(w * d_loc[l]);
  }
}

// The shared body of the public functions: out (if given) gets the row sums of ln p, dhead (if
// given) weight·∂/∂head added, dx (if given) weight·∂/∂x added.
template <typename T>
void log_prob_pass(const Eigen::Ref<const Matrix<T>>& head, const Eigen::Ref<const Matrix<T>>& x,
                   Eigen::Ref<Vector<T>>* out, T weight, Eigen::Ref<Matrix<T>>* dhead,
                   Eigen::Ref<Matrix<T>>* dx) {
  const Index d = x.cols();
  eigen_assert(head.cols() == 3 * d && head.rows() == x.rows());
  eigen_assert(!out || out->size() == x.rows());
  eigen_assert(!dhead || (dhead->rows() == head.rows() && dhead->cols() == head.cols()));
  eigen_assert(!dx || (dx->rows() == x.rows() && dx->cols() == x.cols()));
  const double w = weight;
  for (Index b = 0; b < x.rows(); ++b) {
    double sum = 0;
    for (Index j = 0; j < d; j += kLanes) {
      const Index len = std::min<Index>(kLanes, d - j);
      const Chunk c(head, x, b, j, len);
      const Terms t(c);
      if (out) {
        const Lanes lp = log_density(t);
        for (Index l = 0; l < len; ++l) sum += lp[l];
      }
      if (dhead) add_gradient<T>(c, t, w, b, j, len, *dhead, dx);
    }
    if (out) (*out)[b] = T(sum);
  }
}

}  // namespace

template <typename T>
void student_t_log_prob(const Eigen::Ref<const Matrix<T>>& head,
                        const Eigen::Ref<const Matrix<T>>& x, Eigen::Ref<Vector<T>> out) {
  log_prob_pass<T>(head, x, &out, T(0), nullptr, nullptr);
}

template <typename T>
void student_t_log_prob_and_backward(const Eigen::Ref<const Matrix<T>>& head,
                                     const Eigen::Ref<const Matrix<T>>& x,
                                     Eigen::Ref<Vector<T>> out, T weight,
                                     Eigen::Ref<Matrix<T>> dhead) {
  log_prob_pass<T>(head, x, &out, weight, &dhead, nullptr);
}

template <typename T>
void student_t_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                                 const Eigen::Ref<const Matrix<T>>& x, T weight,
                                 Eigen::Ref<Matrix<T>> dhead) {
  log_prob_pass<T>(head, x, nullptr, weight, &dhead, nullptr);
}

template <typename T>
void student_t_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                                 const Eigen::Ref<const Matrix<T>>& x, T weight,
                                 Eigen::Ref<Matrix<T>> dhead, Eigen::Ref<Matrix<T>> dx) {
  log_prob_pass<T>(head, x, nullptr, weight, &dhead, &dx);
}

#define PHRI_INSTANTIATE_STUDENT_T(T)                                                             \
  template void student_t_log_prob<T>(const Eigen::Ref<const Matrix<T>>&,                         \
                                      const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Vector<T>>); \
  template void student_t_log_prob_and_backward<T>(                                               \
      const Eigen::Ref<const Matrix<T>>&, const Eigen::Ref<const Matrix<T>>&,                     \
      Eigen::Ref<Vector<T>>, T, Eigen::Ref<Matrix<T>>);                                           \
  template void student_t_log_prob_backward<T>(const Eigen::Ref<const Matrix<T>>&,                \
                                               const Eigen::Ref<const Matrix<T>>&, T,             \
                                               Eigen::Ref<Matrix<T>>);                            \
  template void student_t_log_prob_backward<T>(const Eigen::Ref<const Matrix<T>>&,                \
                                               const Eigen::Ref<const Matrix<T>>&, T,             \
                                               Eigen::Ref<Matrix<T>>, Eigen::Ref<Matrix<T>>);

PHRI_INSTANTIATE_STUDENT_T(float)
PHRI_INSTANTIATE_STUDENT_T(double)
#undef PHRI_INSTANTIATE_STUDENT_T

}  // namespace phri
