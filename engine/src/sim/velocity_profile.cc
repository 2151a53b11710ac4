#include "phri/velocity_profile.h"

namespace phri {

VelocityProfile VelocityProfile::Trapezoid(double v, double t_a, double t_c) {
  return VelocityProfile(Kind::kTrapezoid, v, t_a, t_c);
}

VelocityProfile VelocityProfile::Cosine(double v, double t_s) {
  return VelocityProfile(Kind::kCosine, v, t_s, 0.0);
}

double VelocityProfile::period() const {
  return kind_ == Kind::kTrapezoid ? 4.0 * a_ + 2.0 * b_ : a_;
}

double VelocityProfile::velocity(double t) const {
  if (kind_ == Kind::kCosine) return v_ * std::cos(2.0 * M_PI * t / a_);
  // Trapezoid (Appendix B), t reset every period.
  const double t_a = a_, t_c = b_;
  t = std::fmod(t, period());
  if (t < t_a) return v_ * t / t_a;
  if (t <= t_a + t_c) return v_;
  if (t < 3 * t_a + t_c) return v_ - v_ * (t - (t_a + t_c)) / t_a;
  if (t <= 3 * t_a + 2 * t_c) return -v_;
  return -v_ + v_ * (t - (3 * t_a + 2 * t_c)) / t_a;
}

ReferenceGenerator::Sample ReferenceGenerator::next() {
  const double velocity = profile_.velocity(static_cast<double>(step_) * dt_);
  angle_ += velocity * dt_;
  ++step_;
  return {angle_, velocity};
}

}  // namespace phri
