#include "phri/free_response.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include "phri/reservoir.h"
#include "phri/rng.h"

namespace phri {
namespace {

constexpr int kFftLength = FreeResponse::kFreeSteps;
constexpr int kBins = kFftLength / 2 + 1;

// FFTW's planner keeps global state and only plan execution is thread-safe; plans and their
// buffers are made and destroyed under this lock.
std::mutex& fftw_planner_mutex() {
  static std::mutex mutex;
  return mutex;
}

// A real-to-complex FFT of kFftLength points with its own buffers.
class RealFft {
 public:
  RealFft() {
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    in_ = fftwf_alloc_real(kFftLength);
    out_ = fftwf_alloc_complex(kBins);
    plan_ = fftwf_plan_dft_r2c_1d(kFftLength, in_, out_, FFTW_ESTIMATE);
  }
  ~RealFft() {
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    fftwf_destroy_plan(plan_);
    fftwf_free(in_);
    fftwf_free(out_);
  }
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;

  // Adds |X_k| / length to spectrum[k] for the mean-removed series x[0..length), zero-padded.
  void accumulate_magnitude(const float* x, int stride, int length, std::vector<double>& spectrum) {
    double mean = 0;
    for (int t = 0; t < length; ++t) mean += x[t * stride];
    mean /= length;
    for (int t = 0; t < kFftLength; ++t) {
      in_[t] = t < length ? static_cast<float>(x[t * stride] - mean) : 0.0f;
    }
    fftwf_execute(plan_);
    for (int k = 0; k < kBins; ++k) {
      spectrum[k] += std::hypot(double(out_[k][0]), double(out_[k][1])) / length;
    }
  }

 private:
  float* in_ = nullptr;
  fftwf_complex* out_ = nullptr;
  fftwf_plan plan_ = nullptr;
};

Status check_options(const FreeResponseOptions& o) {
  if (o.n < 1 || o.n > FreeResponse::kMaxNeurons) {
    return Status::InvalidArgument("n must be in [1, " + std::to_string(FreeResponse::kMaxNeurons) +
                                   "]")
        .with_field("n");
  }
  if (o.inputs < 1 || o.inputs > FreeResponse::kMaxInputs) {
    return Status::InvalidArgument("inputs must be in [1, " +
                                   std::to_string(FreeResponse::kMaxInputs) + "]")
        .with_field("inputs");
  }
  if (o.sample_neurons < 1) {
    return Status::InvalidArgument("sample_neurons must be at least 1")
        .with_field("sample_neurons");
  }
  return Status::Ok();
}

// Re(h_t) of every neuron, [kSteps, n].
MatrixF simulate(const FreeResponseOptions& o) {
  Rng rng(o.seed);
  Rng input_rng = rng.split(1);
  const Reservoir reservoir =
      Reservoir::create(o.n, o.inputs, o.complex, rng, /*zero_bias=*/true, o.knobs);
  ReservoirState state;
  state.reset(1, o.n);
  MatrixF u(1, o.inputs), re(1, o.n), all(FreeResponse::kSteps, o.n);
  for (int t = 0; t < FreeResponse::kSteps; ++t) {
    for (int i = 0; i < o.inputs; ++i) {
      u(0, i) =
          t < FreeResponse::kInputSteps ? static_cast<float>(input_rng.uniform(-1.0, 1.0)) : 0.0f;
    }
    reservoir.step(u, state);
    Reservoir::real_part(state, re);
    all.row(t) = re.row(0);
  }
  return all;
}

double rms(const MatrixF& all, int begin, int end) {
  double sum = 0;
  for (int t = begin; t < end; ++t) sum += all.row(t).cast<double>().squaredNorm();
  return std::sqrt(sum / (double(end - begin) * all.cols()));
}

std::vector<double> dominant_peaks(const std::vector<double>& s, const std::vector<double>& f) {
  const double largest = *std::max_element(s.begin(), s.end());
  if (largest < 1e-6) return {};
  std::vector<int> peaks;
  for (size_t k = 1; k < s.size(); ++k) {
    const bool above_left = s[k] > s[k - 1];
    const bool not_below_right = k + 1 == s.size() || s[k] >= s[k + 1];
    if (above_left && not_below_right) peaks.push_back(static_cast<int>(k));
  }
  std::stable_sort(peaks.begin(), peaks.end(), [&](int a, int b) { return s[a] > s[b]; });
  std::vector<double> out;
  for (int k : peaks) {
    if (out.size() == 5 || s[k] < 0.1 * s[peaks[0]]) break;
    out.push_back(f[k]);
  }
  return out;
}

}  // namespace

Result<FreeResponse> free_response(const FreeResponseOptions& options) {
  Status status = check_options(options);
  if (!status.ok()) return status;
  const int n = options.n;
  const MatrixF all = simulate(options);

  FreeResponse r;
  const int sample = std::min(options.sample_neurons, n);
  r.traces.resize(FreeResponse::kSteps, sample);
  for (int i = 0; i < sample; ++i) {
    r.neurons.push_back(static_cast<int>(int64_t(i) * n / sample));
    r.traces.col(i) = all.col(r.neurons.back());
  }

  r.frequencies.resize(kBins);
  for (int k = 0; k < kBins; ++k) r.frequencies[k] = double(k) / kFftLength;
  r.spectrum_input.assign(kBins, 0.0);
  r.spectrum_free.assign(kBins, 0.0);
  {
    RealFft fft;
    const int stride = static_cast<int>(all.cols());  // row-major: a neuron's series is strided
    for (int j = 0; j < n; ++j) {
      fft.accumulate_magnitude(all.data() + j, stride, FreeResponse::kInputSteps, r.spectrum_input);
      fft.accumulate_magnitude(all.data() + int64_t(FreeResponse::kInputSteps) * stride + j, stride,
                               FreeResponse::kFreeSteps, r.spectrum_free);
    }
  }
  for (int k = 0; k < kBins; ++k) {
    r.spectrum_input[k] /= n;
    r.spectrum_free[k] /= n;
  }

  r.rms_input = rms(all, 0, FreeResponse::kInputSteps);
  r.rms_free = rms(all, FreeResponse::kSteps - 100, FreeResponse::kSteps);
  r.ratio = r.rms_input > 0 ? r.rms_free / r.rms_input : 0.0;
  r.dominant_frequencies = dominant_peaks(r.spectrum_free, r.frequencies);
  return r;
}

}  // namespace phri
