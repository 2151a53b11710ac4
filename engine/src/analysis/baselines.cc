#include "phri/baselines.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

namespace phri {
namespace {

using Dense = Eigen::MatrixXd;  // column-major, for the solvers
using RowVectorD = RowVector<double>;

constexpr double kRidge = 1e-6;

double nan() {
  return std::numeric_limits<double>::quiet_NaN();
}

Status check_options(const BaselineOptions& o) {
  const std::pair<const char*, int> values[] = {
      {"state_dim", o.state_dim}, {"horizon", o.horizon}, {"stride", o.stride}};
  for (const auto& [name, value] : values) {
    if (value < 1) {
      return Status::InvalidArgument(std::string(name) + " must be at least 1, got " +
                                     std::to_string(value))
          .with_field(name);
    }
  }
  return Status::Ok();
}

Status check_normalization(const Normalization& n, int obs_dim, int act_dim) {
  const struct {
    const char* name;
    const VectorD& v;
    Index size;
    bool positive;
  } parts[] = {{"obs_mean", n.obs_mean, obs_dim, false},
               {"obs_std", n.obs_std, obs_dim, true},
               {"act_mean", n.act_mean, act_dim, false},
               {"act_std", n.act_std, act_dim, true}};
  for (const auto& p : parts) {
    const bool fits =
        p.v.size() == p.size && p.v.allFinite() && (!p.positive || (p.v.array() > 0).all());
    if (!fits) {
      return Status::InvalidArgument(std::string("normalization ") + p.name + " must have " +
                                     std::to_string(p.size) + " finite values" +
                                     (p.positive ? " above 0" : ""));
    }
  }
  return Status::Ok();
}

Status check_trajectory(const Trajectory& t, int obs_dim, int act_dim) {
  if (t.obs.cols() != obs_dim || t.act.cols() != act_dim || t.obs.rows() != t.act.rows()) {
    return Status::InvalidArgument("trajectory " + t.file +
                                   ": shape does not match obs_dim/act_dim");
  }
  if (!t.obs.allFinite() || !t.act.allFinite()) {
    return Status::InvalidArgument("trajectory " + t.file + ": non-finite value");
  }
  return Status::Ok();
}

// A trajectory in normalized units.
struct Steps {
  MatrixD obs;  // [T, obs_dim]
  MatrixD act;  // [T, act_dim]
};

Steps normalize(const Trajectory& t, const Normalization& n) {
  Steps s;
  s.obs =
      ((t.obs.rowwise() - n.obs_mean.transpose()).array().rowwise() / n.obs_std.transpose().array())
          .matrix();
  s.act =
      ((t.act.rowwise() - n.act_mean.transpose()).array().rowwise() / n.act_std.transpose().array())
          .matrix();
  return s;
}

// Rows t = 0 … T−2 of [o_t, o_{t−1}, u_t, 1] with o_{−1} = o_0, where u_t = a_t (lag 0) or
// a_{t−1} (lag 1, a_{−1} = 0). Needs T ≥ 2.
MatrixD inputs(const Steps& s, int action_lag) {
  const Index rows = s.obs.rows() - 1;
  const Index n = s.obs.cols();
  const Index m = s.act.cols();
  MatrixD x(rows, 2 * n + m + 1);
  x.leftCols(n) = s.obs.topRows(rows);
  x.block(0, n, 1, n) = s.obs.row(0);
  x.block(1, n, rows - 1, n) = s.obs.topRows(rows - 1);
  if (action_lag == 0) {
    x.block(0, 2 * n, rows, m) = s.act.topRows(rows);
  } else {
    x.block(0, 2 * n, 1, m).setZero();
    x.block(1, 2 * n, rows - 1, m) = s.act.topRows(rows - 1);
  }
  x.col(2 * n + m).setOnes();
  return x;
}

// One row [o, o_prev, a, 1], as inputs() lays them out.
RowVectorD input_row(const RowVectorD& o, const RowVectorD& o_prev, const RowVectorD& a) {
  RowVectorD x(2 * o.size() + a.size() + 1);
  x << o, o_prev, a, 1.0;
  return x;
}

// Normal equations of y ≈ x·W, summed over blocks of rows.
class LeastSquares {
 public:
  LeastSquares(Index inputs, Index outputs)
      : gram_(Dense::Zero(inputs, inputs)), cross_(Dense::Zero(inputs, outputs)) {}
  void add(const MatrixD& x, const MatrixD& y) {
    gram_.noalias() += x.transpose() * x;
    cross_.noalias() += x.transpose() * y;
  }
  // W [inputs, outputs], with a ridge of kRidge × the mean of the normal equations' diagonal.
  MatrixD solve() const {
    Dense a = gram_;
    a.diagonal().array() += kRidge * gram_.diagonal().mean();
    return a.ldlt().solve(cross_);
  }

 private:
  Dense gram_, cross_;
};

// Mean and second moment of observation rows. In normalized units the training mean is close
// to 0, so the covariance from the raw second moment loses nothing to cancellation.
class Covariance {
 public:
  explicit Covariance(Index dim) : sum_(VectorD::Zero(dim)), second_(Dense::Zero(dim, dim)) {}
  void add(const MatrixD& rows) {
    sum_ += rows.colwise().sum().transpose();
    second_.noalias() += rows.transpose() * rows;
    count_ += static_cast<double>(rows.rows());
  }
  RowVectorD mean() const { return (sum_ / count_).transpose(); }
  // The top k principal directions as columns [dim, min(k, dim)].
  MatrixD top_directions(int k) const {
    const VectorD mu = sum_ / count_;
    const Dense cov = second_ / count_ - mu * mu.transpose();
    Eigen::SelfAdjointEigenSolver<Dense> eigen(cov);  // eigenvalues ascending
    const Index keep = std::min<Index>(k, cov.cols());
    return eigen.eigenvectors().rightCols(keep);
  }

 private:
  VectorD sum_;
  Dense second_;
  double count_ = 0;
};

// What the training split fits.
struct Fit {
  MatrixD obs_w;    // ô_{t+1} = [o_t, o_{t−1}, a_t, 1]·obs_w
  MatrixD act_w;    // ã_t = [o_t, o_{t−1}, a_{t−1}, 1]·act_w
  RowVectorD mean;  // of the training observations
  MatrixD basis;    // top principal directions of the training observations, as columns
};

// A pooled mean: squared errors and how many values they cover.
struct Pooled {
  double sum = 0;
  double count = 0;
  void add(double squared_errors, double values) {
    sum += squared_errors;
    count += values;
  }
  double mean() const { return count > 0 ? sum / count : nan(); }
};

// One split's pooled squared errors.
class SplitScore {
 public:
  explicit SplitScore(int horizon)
      : open_persistence_(static_cast<size_t>(horizon)),
        open_linear_(static_cast<size_t>(horizon)) {}

  void add(const Steps& s, const Fit& fit, const BaselineOptions& o) {
    const Index rows = s.obs.rows() - 1;
    if (rows < 1) return;
    const double obs_values = static_cast<double>(rows * s.obs.cols());
    const double act_values = static_cast<double>(rows * s.act.cols());
    const auto target = s.obs.bottomRows(rows);
    const auto actions = s.act.topRows(rows);
    obs_persistence_.add((target - s.obs.topRows(rows)).squaredNorm(), obs_values);
    obs_linear_.add((target - inputs(s, 0) * fit.obs_w).squaredNorm(), obs_values);
    const MatrixD centred = target.rowwise() - fit.mean;
    obs_rank_.add((centred - centred * fit.basis * fit.basis.transpose()).squaredNorm(),
                  obs_values);
    act_zero_.add(actions.squaredNorm(), act_values);
    act_ones_.add((actions.array() - 1.0).square().sum(), act_values);
    act_linear_.add((actions - inputs(s, 1) * fit.act_w).squaredNorm(), act_values);
    add_open_loop(s, fit, o);
  }

  SplitBaselines result() const {
    SplitBaselines b;
    b.obs = {obs_persistence_.mean(), obs_linear_.mean(), obs_rank_.mean()};
    b.action = {act_zero_.mean(), act_ones_.mean(), act_linear_.mean()};
    for (size_t k = 0; k < open_persistence_.size(); ++k) {
      b.open_loop.persistence.push_back(open_persistence_[k].mean());
      b.open_loop.linear.push_back(open_linear_[k].mean());
    }
    return b;
  }

 private:
  // From each start t0, k = 1 … horizon steps without reading an observation.
  void add_open_loop(const Steps& s, const Fit& fit, const BaselineOptions& o) {
    const Index last = s.obs.rows() - 1;
    const double values = static_cast<double>(s.obs.cols());
    for (Index t0 = o.stride; t0 + o.horizon <= last; t0 += o.stride) {
      RowVectorD prev = s.obs.row(t0 - 1);
      RowVectorD cur = s.obs.row(t0);
      for (int k = 1; k <= o.horizon; ++k) {
        const Index t = t0 + k;
        open_persistence_[k - 1].add((s.obs.row(t) - s.obs.row(t0)).squaredNorm(), values);
        RowVectorD next = input_row(cur, prev, s.act.row(t - 1)) * fit.obs_w;
        open_linear_[k - 1].add((s.obs.row(t) - next).squaredNorm(), values);
        prev = std::move(cur);
        cur = std::move(next);
      }
    }
  }

  Pooled obs_persistence_, obs_linear_, obs_rank_, act_zero_, act_ones_, act_linear_;
  std::vector<Pooled> open_persistence_, open_linear_;  // [horizon]
};

// The two passes: training trajectories first, then fit(), then the scored ones.
class Computation {
 public:
  static Result<Computation> start(int obs_dim, int act_dim, Normalization normalization,
                                   const BaselineOptions& options) {
    if (Status s = check_options(options); !s.ok()) return s;
    if (Status s = check_normalization(normalization, obs_dim, act_dim); !s.ok()) return s;
    return Computation(obs_dim, act_dim, std::move(normalization), options);
  }

  Status add_training(const Trajectory& t) {
    if (Status s = check_trajectory(t, obs_dim_, act_dim_); !s.ok()) return s;
    const Steps s = normalize(t, normalization_);
    covariance_.add(s.obs);
    if (s.obs.rows() < 2) return Status::Ok();
    const Index rows = s.obs.rows() - 1;
    obs_fit_.add(inputs(s, 0), s.obs.bottomRows(rows));
    act_fit_.add(inputs(s, 1), s.act.topRows(rows));
    training_steps_ += rows;
    return Status::Ok();
  }

  Status fit() {
    if (training_steps_ == 0) {
      return Status::FailedPrecondition("the training split has no step to fit the baselines on");
    }
    fit_ = {obs_fit_.solve(), act_fit_.solve(), covariance_.mean(),
            covariance_.top_directions(options_.state_dim)};
    return Status::Ok();
  }

  // A val or test trajectory (others are left out).
  Status add_scored(const Trajectory& t) {
    SplitScore* score = t.split == "val" ? &val_ : t.split == "test" ? &test_ : nullptr;
    if (score == nullptr) return Status::Ok();
    if (Status s = check_trajectory(t, obs_dim_, act_dim_); !s.ok()) return s;
    score->add(normalize(t, normalization_), fit_, options_);
    return Status::Ok();
  }

  Baselines result() const {
    return {options_.state_dim, options_.horizon, options_.stride, val_.result(), test_.result()};
  }

 private:
  Computation(int obs_dim, int act_dim, Normalization normalization, const BaselineOptions& o)
      : obs_dim_(obs_dim),
        act_dim_(act_dim),
        normalization_(std::move(normalization)),
        options_(o),
        obs_fit_(2 * obs_dim + act_dim + 1, obs_dim),
        act_fit_(2 * obs_dim + act_dim + 1, act_dim),
        covariance_(obs_dim),
        val_(o.horizon),
        test_(o.horizon) {}

  int obs_dim_, act_dim_;
  Normalization normalization_;
  BaselineOptions options_;
  LeastSquares obs_fit_, act_fit_;
  Covariance covariance_;
  Index training_steps_ = 0;
  Fit fit_;
  SplitScore val_, test_;
};

bool has_no_normalization(const Normalization& n) {
  return n.obs_mean.size() == 0 && n.obs_std.size() == 0 && n.act_mean.size() == 0 &&
         n.act_std.size() == 0;
}

nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json numbers(const std::vector<double>& values) {
  nlohmann::json out = nlohmann::json::array();
  for (double v : values) out.push_back(number(v));
  return out;
}

nlohmann::json split_json(const SplitBaselines& b) {
  return {{"obs_mse",
           {{"persistence", number(b.obs.persistence)},
            {"linear", number(b.obs.linear)},
            {"rank_k", number(b.obs.rank_k)}}},
          {"action_mse",
           {{"zero", number(b.action.zero)},
            {"ones", number(b.action.ones)},
            {"linear", number(b.action.linear)}}},
          {"open_loop_obs_mse",
           {{"persistence", numbers(b.open_loop.persistence)},
            {"linear", numbers(b.open_loop.linear)}}}};
}

}  // namespace

Result<Baselines> compute_baselines(const Dataset& dataset, const BaselineOptions& options) {
  Normalization normalization = dataset.normalization;
  if (has_no_normalization(normalization)) {
    Result<Normalization> computed = compute_normalization(dataset);
    if (!computed.ok()) return computed.status();
    normalization = std::move(*computed);
  }
  Result<Computation> c =
      Computation::start(dataset.obs_dim, dataset.act_dim, std::move(normalization), options);
  if (!c.ok()) return c.status();
  for (const Trajectory& t : dataset.trajectories) {
    if (t.split != "train") continue;
    if (Status s = c->add_training(t); !s.ok()) return s;
  }
  if (Status s = c->fit(); !s.ok()) return s;
  for (const Trajectory& t : dataset.trajectories) {
    if (Status s = c->add_scored(t); !s.ok()) return s;
  }
  return c->result();
}

Result<Baselines> compute_baselines_folder(const std::string& dir, const BaselineOptions& options) {
  if (Status s = check_options(options); !s.ok()) return s;
  std::optional<Computation> c;
  Result<Dataset> header =
      read_dataset_streamed(dir, [&](const Dataset& h, size_t, const Trajectory& t) {
        if (!c) {
          Result<Computation> made =
              Computation::start(h.obs_dim, h.act_dim, h.normalization, options);
          if (!made.ok()) return made.status();
          c.emplace(std::move(*made));
        }
        return t.split == "train" ? c->add_training(t) : Status::Ok();
      });
  if (!header.ok()) return header.status();
  if (!c) return Status::FailedPrecondition("the dataset has no trajectory");
  if (Status s = c->fit(); !s.ok()) return s;
  for (const char* split : {"val", "test"}) {
    for (int i : split_indices(*header, split)) {
      Result<Trajectory> t = read_trajectory(dir, *header, static_cast<size_t>(i));
      if (!t.ok()) return t.status();
      if (Status s = c->add_scored(*t); !s.ok()) return s;
    }
  }
  return c->result();
}

nlohmann::json to_json(const Baselines& b) {
  return {{"state_dim", b.state_dim},
          {"horizon", b.horizon},
          {"stride", b.stride},
          {"val", split_json(b.val)},
          {"test", split_json(b.test)}};
}

}  // namespace phri
