// GCC 12 reports false -W(maybe-)uninitialized inside its AVX-512 intrinsics when Eigen's
// kernels are inlined here; the pragmas must precede every include to reach them.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"

#include "phri/student_t.h"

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

template <typename T>
void student_t_log_prob(const Eigen::Ref<const Matrix<T>>& head,
                        const Eigen::Ref<const Matrix<T>>& x, Eigen::Ref<Vector<T>> out) {
  const Index d = x.cols();
  eigen_assert(head.cols() == 3 * d && head.rows() == x.rows() && out.size() == x.rows());
  for (Index b = 0; b < x.rows(); ++b) {
    double sum = 0;
    for (Index j = 0; j < d; ++j) {
      const double sigma = scale_from_raw(static_cast<double>(head(b, d + j)));
      const double nu = dof_from_raw(static_cast<double>(head(b, 2 * d + j)));
      const double z = (static_cast<double>(x(b, j)) - static_cast<double>(head(b, j))) / sigma;
      sum += log_gamma(0.5 * (nu + 1)) - log_gamma(0.5 * nu) - 0.5 * (std::log(nu) + kLogPi) -
             std::log(sigma) - 0.5 * (nu + 1) * std::log1p(z * z / nu);
    }
    out[b] = T(sum);
  }
}

namespace {

// The shared body of both student_t_log_prob_backward overloads; dx may be null.
template <typename T>
void log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                       const Eigen::Ref<const Matrix<T>>& x, T weight, Eigen::Ref<Matrix<T>>& dhead,
                       Eigen::Ref<Matrix<T>>* dx) {
  const Index d = x.cols();
  eigen_assert(head.cols() == 3 * d && head.rows() == x.rows());
  eigen_assert(dhead.rows() == head.rows() && dhead.cols() == head.cols());
  const double w = weight;
  for (Index b = 0; b < x.rows(); ++b) {
    for (Index j = 0; j < d; ++j) {
      const double raw_scale = head(b, d + j), raw_dof = head(b, 2 * d + j);
      const double sigma = scale_from_raw(raw_scale);
      const double nu = dof_from_raw(raw_dof);
      const double z = (static_cast<double>(x(b, j)) - static_cast<double>(head(b, j))) / sigma;
      const double z2 = z * z, q = nu + z2;
      const double d_loc = (nu + 1) * z / (sigma * q);
      const double d_sigma = ((nu + 1) * z2 / q - 1) / sigma;
      const double d_nu = 0.5 * (digamma(0.5 * (nu + 1)) - digamma(0.5 * nu)) - 0.5 / nu -
                          0.5 * std::log1p(z2 / nu) + 0.5 * (nu + 1) * z2 / (nu * q);
      dhead(b, j) += T(w * d_loc);
      dhead(b, d + j) += T(w * d_sigma * sigmoid(raw_scale));
      dhead(b, 2 * d + j) += T(w * d_nu * sigmoid(raw_dof));
      if (dx) (*dx)(b, j) -= T(w * d_loc);
    }
  }
}

}  // namespace

template <typename T>
void student_t_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                                 const Eigen::Ref<const Matrix<T>>& x, T weight,
                                 Eigen::Ref<Matrix<T>> dhead) {
  log_prob_backward<T>(head, x, weight, dhead, nullptr);
}

template <typename T>
void student_t_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                                 const Eigen::Ref<const Matrix<T>>& x, T weight,
                                 Eigen::Ref<Matrix<T>> dhead, Eigen::Ref<Matrix<T>> dx) {
  eigen_assert(dx.rows() == x.rows() && dx.cols() == x.cols());
  log_prob_backward<T>(head, x, weight, dhead, &dx);
}

#define PHRI_INSTANTIATE_STUDENT_T(T)                                                             \
  template void student_t_log_prob<T>(const Eigen::Ref<const Matrix<T>>&,                         \
                                      const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Vector<T>>); \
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
