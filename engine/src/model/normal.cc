#include "phri/normal.h"

namespace phri {
namespace {

constexpr double kHalfLog2Pi = 0.91893853320467274178;  // ½·ln(2π)

}  // namespace

template <typename T>
void normal_scale(const Eigen::Ref<const Matrix<T>>& head, Eigen::Ref<Matrix<T>> scale) {
  const Index d = head.cols() / 2;
  eigen_assert(scale.rows() == head.rows() && scale.cols() == d);
  for (Index b = 0; b < head.rows(); ++b)
    for (Index j = 0; j < d; ++j) scale(b, j) = scale_from_raw(head(b, d + j));
}

template <typename T>
void normal_log_prob(const Eigen::Ref<const Matrix<T>>& head, const Eigen::Ref<const Matrix<T>>& x,
                     Eigen::Ref<Vector<T>> out) {
  const Index d = x.cols();
  eigen_assert(head.cols() == 2 * d && head.rows() == x.rows() && out.size() == x.rows());
  for (Index b = 0; b < x.rows(); ++b) {
    T sum = 0;
    for (Index j = 0; j < d; ++j) {
      const T sigma = scale_from_raw(head(b, d + j));
      const T z = (x(b, j) - head(b, j)) / sigma;
      sum += T(-0.5) * z * z - std::log(sigma) - T(kHalfLog2Pi);
    }
    out[b] = sum;
  }
}

namespace {

// The shared body of both normal_log_prob_backward overloads; dx may be null.
template <typename T>
void log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                       const Eigen::Ref<const Matrix<T>>& x, T weight, Eigen::Ref<Matrix<T>>& dhead,
                       Eigen::Ref<Matrix<T>>* dx) {
  const Index d = x.cols();
  eigen_assert(head.cols() == 2 * d && head.rows() == x.rows());
  eigen_assert(dhead.rows() == head.rows() && dhead.cols() == head.cols());
  for (Index b = 0; b < x.rows(); ++b) {
    for (Index j = 0; j < d; ++j) {
      const T raw = head(b, d + j);
      const T sigma = scale_from_raw(raw);
      const T z = (x(b, j) - head(b, j)) / sigma;
      const T d_mu = z / sigma;                  // ∂/∂μ of −½z²
      const T d_sigma = (z * z - T(1)) / sigma;  // ∂/∂σ of −½z² − ln σ
      dhead(b, j) += weight * d_mu;
      dhead(b, d + j) += weight * d_sigma * sigmoid(raw);
      if (dx) (*dx)(b, j) -= weight * d_mu;
    }
  }
}

}  // namespace

template <typename T>
void normal_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                              const Eigen::Ref<const Matrix<T>>& x, T weight,
                              Eigen::Ref<Matrix<T>> dhead) {
  log_prob_backward<T>(head, x, weight, dhead, nullptr);
}

template <typename T>
void normal_log_prob_backward(const Eigen::Ref<const Matrix<T>>& head,
                              const Eigen::Ref<const Matrix<T>>& x, T weight,
                              Eigen::Ref<Matrix<T>> dhead, Eigen::Ref<Matrix<T>> dx) {
  eigen_assert(dx.rows() == x.rows() && dx.cols() == x.cols());
  log_prob_backward<T>(head, x, weight, dhead, &dx);
}

template <typename T>
void normal_sample(const Eigen::Ref<const Matrix<T>>& head, const Eigen::Ref<const Matrix<T>>& eps,
                   Eigen::Ref<Matrix<T>> x) {
  const Index d = eps.cols();
  eigen_assert(head.cols() == 2 * d && head.rows() == eps.rows());
  eigen_assert(x.rows() == eps.rows() && x.cols() == d);
  for (Index b = 0; b < eps.rows(); ++b)
    for (Index j = 0; j < d; ++j) x(b, j) = head(b, j) + scale_from_raw(head(b, d + j)) * eps(b, j);
}

template <typename T>
void normal_sample_backward(const Eigen::Ref<const Matrix<T>>& head,
                            const Eigen::Ref<const Matrix<T>>& eps,
                            const Eigen::Ref<const Matrix<T>>& dx, Eigen::Ref<Matrix<T>> dhead) {
  const Index d = eps.cols();
  eigen_assert(head.cols() == 2 * d && dx.rows() == eps.rows() && dx.cols() == d);
  eigen_assert(dhead.rows() == head.rows() && dhead.cols() == head.cols());
  for (Index b = 0; b < eps.rows(); ++b) {
    for (Index j = 0; j < d; ++j) {
      dhead(b, j) += dx(b, j);
      dhead(b, d + j) += dx(b, j) * eps(b, j) * sigmoid(head(b, d + j));
    }
  }
}

template <typename T>
void normal_kl(const Eigen::Ref<const Matrix<T>>& q, const Eigen::Ref<const Matrix<T>>& p,
               Eigen::Ref<Vector<T>> out) {
  const Index d = q.cols() / 2;
  eigen_assert(p.rows() == q.rows() && p.cols() == q.cols() && out.size() == q.rows());
  for (Index b = 0; b < q.rows(); ++b) {
    T sum = 0;
    for (Index j = 0; j < d; ++j) {
      const T sq = scale_from_raw(q(b, d + j));
      const T sp = scale_from_raw(p(b, d + j));
      const T diff = q(b, j) - p(b, j);
      sum += std::log(sp / sq) + (sq * sq + diff * diff) / (T(2) * sp * sp) - T(0.5);
    }
    out[b] = sum;
  }
}

template <typename T>
void normal_kl_backward(const Eigen::Ref<const Matrix<T>>& q, const Eigen::Ref<const Matrix<T>>& p,
                        T weight, Eigen::Ref<Matrix<T>> dq, Eigen::Ref<Matrix<T>> dp) {
  const Index d = q.cols() / 2;
  eigen_assert(p.rows() == q.rows() && p.cols() == q.cols());
  eigen_assert(dq.rows() == q.rows() && dq.cols() == q.cols());
  eigen_assert(dp.rows() == p.rows() && dp.cols() == p.cols());
  for (Index b = 0; b < q.rows(); ++b) {
    for (Index j = 0; j < d; ++j) {
      const T raw_q = q(b, d + j), raw_p = p(b, d + j);
      const T sq = scale_from_raw(raw_q), sp = scale_from_raw(raw_p);
      const T diff = q(b, j) - p(b, j);
      const T inv_vp = T(1) / (sp * sp);
      const T d_mu = diff * inv_vp;            // ∂/∂μq = −∂/∂μp
      const T d_sq = sq * inv_vp - T(1) / sq;  // ∂/∂σq
      const T d_sp = T(1) / sp - (sq * sq + diff * diff) * inv_vp / sp;  // ∂/∂σp
      dq(b, j) += weight * d_mu;
      dp(b, j) -= weight * d_mu;
      dq(b, d + j) += weight * d_sq * sigmoid(raw_q);
      dp(b, d + j) += weight * d_sp * sigmoid(raw_p);
    }
  }
}

#define PHRI_INSTANTIATE_NORMAL(T)                                                             \
  template void normal_scale<T>(const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Matrix<T>>);    \
  template void normal_log_prob<T>(const Eigen::Ref<const Matrix<T>>&,                         \
                                   const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Vector<T>>); \
  template void normal_log_prob_backward<T>(const Eigen::Ref<const Matrix<T>>&,                \
                                            const Eigen::Ref<const Matrix<T>>&, T,             \
                                            Eigen::Ref<Matrix<T>>);                            \
  template void normal_log_prob_backward<T>(const Eigen::Ref<const Matrix<T>>&,                \
                                            const Eigen::Ref<const Matrix<T>>&, T,             \
                                            Eigen::Ref<Matrix<T>>, Eigen::Ref<Matrix<T>>);     \
  template void normal_sample<T>(const Eigen::Ref<const Matrix<T>>&,                           \
                                 const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Matrix<T>>);   \
  template void normal_sample_backward<T>(                                                     \
      const Eigen::Ref<const Matrix<T>>&, const Eigen::Ref<const Matrix<T>>&,                  \
      const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Matrix<T>>);                              \
  template void normal_kl<T>(const Eigen::Ref<const Matrix<T>>&,                               \
                             const Eigen::Ref<const Matrix<T>>&, Eigen::Ref<Vector<T>>);       \
  template void normal_kl_backward<T>(const Eigen::Ref<const Matrix<T>>&,                      \
                                      const Eigen::Ref<const Matrix<T>>&, T,                   \
                                      Eigen::Ref<Matrix<T>>, Eigen::Ref<Matrix<T>>);

PHRI_INSTANTIATE_NORMAL(float)
PHRI_INSTANTIATE_NORMAL(double)
#undef PHRI_INSTANTIATE_NORMAL

}  // namespace phri
