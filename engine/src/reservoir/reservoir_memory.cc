#include "phri/reservoir_memory.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <complex>
#include <map>
#include <string>
#include <utility>

namespace phri {
namespace {

using P = MemoryProtocol;

Status one_input(const Reservoir& reservoir) {
  if (reservoir.input_dim() != 1) {
    return Status::InvalidArgument("the memory probes need a reservoir with one input")
        .with_field("inputs");
  }
  return Status::Ok();
}

float next_input(Rng& rng) {
  return static_cast<float>(P::kInputScale * rng.uniform(-1.0, 1.0));
}

// The readout features of one state: Re(h), then Im(h) for a complex reservoir.
int feature_count(const Reservoir& reservoir) {
  return reservoir.size() * (reservoir.is_complex() ? 2 : 1);
}

void copy_features(const ReservoirState& state, bool complex, double* row) {
  const Index n = state.size();
  for (Index j = 0; j < n; ++j) row[j] = state.re(j, 0);
  if (complex) {
    for (Index j = 0; j < n; ++j) row[n + j] = state.im(j, 0);
  }
}

// The inputs u_t and features of h_t for the scored steps t = kWashout … end.
struct Run {
  VectorD inputs;   // every step, from t = 0
  MatrixD feature;  // [kTrainSteps + kTestSteps, F]
};

Status drive(const Reservoir& reservoir, Rng& rng, Run& run) {
  const int steps = P::kWashout + P::kTrainSteps + P::kTestSteps;
  run.inputs.resize(steps);
  run.feature.resize(P::kTrainSteps + P::kTestSteps, feature_count(reservoir));
  ReservoirState state;
  state.reset(1, reservoir.size());
  MatrixF u(1, 1);
  for (int t = 0; t < steps; ++t) {
    u(0, 0) = next_input(rng);
    run.inputs[t] = u(0, 0);
    reservoir.step(u, state);
    if (t < P::kWashout) continue;
    copy_features(state, reservoir.is_complex(), run.feature.row(t - P::kWashout).data());
  }
  if (!run.feature.allFinite()) {
    return Status::FailedPrecondition("the reservoir's state is not finite");
  }
  return Status::Ok();
}

// Squared correlation of two series (0 when either is constant).
double squared_correlation(const VectorD& a, const VectorD& b) {
  const VectorD da = a.array() - a.mean();
  const VectorD db = b.array() - b.mean();
  const double saa = da.squaredNorm(), sbb = db.squaredNorm();
  if (saa <= 0 || sbb <= 0) return 0;
  const double sab = da.dot(db);
  return sab * sab / (saa * sbb);
}

// Ridge readouts from the centred training features to every delay's target, scored on the
// test steps.
MemoryCapacity score(const Run& run) {
  const Index train = P::kTrainSteps, test = P::kTestSteps, f = run.feature.cols();
  const RowVector<double> mean = run.feature.topRows(train).colwise().mean();
  const MatrixD x = run.feature.rowwise() - mean;
  // targets[s, k−1] = u_{t−k+1} for scored step s (t = kWashout + s).
  MatrixD targets(train + test, P::kMaxDelay);
  for (Index s = 0; s < train + test; ++s) {
    for (int k = 1; k <= P::kMaxDelay; ++k) targets(s, k - 1) = run.inputs[P::kWashout + s - k + 1];
  }
  MatrixD gram = MatrixD::Zero(f, f);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(x.topRows(train).transpose());
  const double lambda = P::kRidge * std::max(gram.diagonal().mean(), 1e-300);
  gram.diagonal().array() += lambda;  // ldlt() reads the lower triangle only
  const RowVector<double> target_mean = targets.topRows(train).colwise().mean();
  const MatrixD centred = targets.topRows(train).rowwise() - target_mean;
  const MatrixD weights = gram.ldlt().solve(x.topRows(train).transpose() * centred);
  const MatrixD predicted = x.bottomRows(test) * weights;

  MemoryCapacity out;
  for (int k = 0; k < P::kMaxDelay; ++k) {
    const double r2 = squared_correlation(predicted.col(k), targets.bottomRows(test).col(k));
    out.r2.push_back(r2);
    out.capacity += r2;
  }
  return out;
}

double distance(const ReservoirState& a, const ReservoirState& b) {
  const double re = (a.re.col(0).cast<double>() - b.re.col(0).cast<double>()).squaredNorm();
  const double im = (a.im.col(0).cast<double>() - b.im.col(0).cast<double>()).squaredNorm();
  return std::sqrt(re + im);
}

Status check_options(const ReservoirMemoryOptions& o) {
  if (o.n < 1 || o.n > P::kMaxNeurons) {
    return Status::InvalidArgument("n must be in [1, " + std::to_string(P::kMaxNeurons) + "]")
        .with_field("n");
  }
  // The knobs' ranges are the config keys' (docs/model.md): checked by the callers (the CLI and
  // the route, as the config table checks rc_radius, rc_leak and rc_phase), since the reservoir
  // layer sits below the training configuration.
  return Status::Ok();
}

}  // namespace

Result<MemoryCapacity> memory_capacity(const Reservoir& reservoir, Rng& inputs) {
  if (Status s = one_input(reservoir); !s.ok()) return s;
  Run run;
  if (Status s = drive(reservoir, inputs, run); !s.ok()) return s;
  return score(run);
}

Result<EchoState> echo_state(const Reservoir& reservoir, Rng& rng) {
  if (Status s = one_input(reservoir); !s.ok()) return s;
  const int n = reservoir.size();
  ReservoirState a, b;
  a.reset(1, n);
  b.reset(1, n);
  for (int j = 0; j < n; ++j) b.re(j, 0) = static_cast<float>(rng.uniform(-1.0, 1.0));
  if (reservoir.is_complex()) {
    for (int j = 0; j < n; ++j) b.im(j, 0) = static_cast<float>(rng.uniform(-1.0, 1.0));
  }
  EchoState out;
  out.distance.push_back(distance(a, b));
  MatrixF u(1, 1);
  for (int t = 1; t <= P::kEchoSteps; ++t) {
    u(0, 0) = next_input(rng);
    reservoir.step(u, a);
    reservoir.step(u, b);
    out.distance.push_back(distance(a, b));
    if (!out.steps && out.distance.back() < P::kEchoThreshold * out.distance[0]) out.steps = t;
  }
  return out;
}

double linearized_radius(const Reservoir& reservoir) {
  // Entry (i, j) of the rows-are-sources matrix: γ_j·w_rc[i, j], plus (1 − γ_j) on the diagonal.
  std::map<std::pair<int32_t, int32_t>, std::complex<double>> entries;
  const auto& gamma = reservoir.gamma();
  const auto as_double = [](cfloat v) { return std::complex<double>(v.real(), v.imag()); };
  for (int j = 0; j < reservoir.size(); ++j) entries[{j, j}] = 1.0 - as_double(gamma[j]);
  for (const SparseEntry& e : reservoir.w_rc()) {
    entries[{e.row, e.col}] += as_double(gamma[e.col]) * as_double(e.value);
  }
  std::vector<SparseEntry> jacobian;
  for (const auto& [at, v] : entries) {
    if (v != 0.0)
      jacobian.push_back({at.first, at.second, cfloat(float(v.real()), float(v.imag()))});
  }
  return spectral_radius(reservoir.size(), jacobian);
}

Result<ReservoirMemory> reservoir_memory(const ReservoirMemoryOptions& options) {
  if (Status s = check_options(options); !s.ok()) return s;
  Rng rng(options.seed);
  Rng memory_rng = rng.split(1), echo_rng = rng.split(2);
  const Reservoir reservoir =
      Reservoir::create(options.n, 1, options.complex, rng, /*zero_bias=*/true, options.knobs);
  ReservoirMemory out;
  Result<MemoryCapacity> memory = memory_capacity(reservoir, memory_rng);
  if (!memory.ok()) return memory.status();
  out.memory = std::move(*memory);
  Result<EchoState> echo = echo_state(reservoir, echo_rng);
  if (!echo.ok()) return echo.status();
  out.echo = std::move(*echo);
  out.linear_radius = linearized_radius(reservoir);
  return out;
}

}  // namespace phri
