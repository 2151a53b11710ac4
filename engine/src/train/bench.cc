#include "phri/bench.h"

#include <sys/resource.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <vector>

#include "phri/cpu_peak.h"
#include "phri/file_io.h"
#include "phri/job_data.h"
#include "phri/matmul.h"
#include "phri/phri_model.h"
#include "phri/reservoir.h"
#include "phri/rng.h"
#include "phri/sweep_table.h"
#include "phri/tensor.h"
#include "phri/trainer.h"

namespace phri {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kObsDim = 60, kActDim = 3;
constexpr long kWarmupSteps = 20;  // not timed; epochs repeat until the time is up

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// CPU time of the process (all threads): unlike wall time, not inflated when other processes
// share the cores.
double process_cpu_seconds() {
  timespec t{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// One batch of random trajectories, staged as a job's data one trajectory at a time: standard
// normal observations and actions, so the normalization is the identity.
Result<JobData> random_job_data(int batch, int steps, uint64_t seed) {
  Result<std::string> scratch = temp_folder();
  if (!scratch.ok()) return scratch.status();
  Normalization identity;
  identity.obs_mean = VectorD::Zero(kObsDim);
  identity.obs_std = VectorD::Ones(kObsDim);
  identity.act_mean = VectorD::Zero(kActDim);
  identity.act_std = VectorD::Ones(kActDim);
  Result<JobDataWriter> w = JobDataWriter::create(*scratch, kObsDim, kActDim, identity);
  if (!w.ok()) return w.status();
  Rng rng(seed);
  Trajectory t;
  t.split = "train";
  for (int i = 0; i < batch; ++i) {
    t.obs = MatrixD(steps, kObsDim);
    t.act = MatrixD(steps, kActDim);
    for (Index k = 0; k < t.obs.size(); ++k) t.obs.data()[k] = rng.normal();
    for (Index k = 0; k < t.act.size(); ++k) t.act.data()[k] = rng.normal();
    Status s = w->add(static_cast<size_t>(i), t);
    if (!s.ok()) return s;
  }
  return w->finish();
}

// Aggregate rate of `threads` independent GEMMs [B, N]·[N, H] running at once, through the
// model's own product (oneDNN) or Eigen's.
double measure_gemm_gflops(int batch, int n, int hidden, int threads, bool eigen) {
  std::vector<MatrixF> a(threads), b(threads), c(threads);
  Rng rng(99);
  for (int k = 0; k < threads; ++k) {
    a[k] = MatrixF(batch, n);
    b[k] = MatrixF(n, hidden);
    c[k] = MatrixF::Zero(batch, hidden);
    for (Index i = 0; i < a[k].size(); ++i) a[k].data()[i] = static_cast<float>(rng.uniform());
    for (Index i = 0; i < b[k].size(); ++i) b[k].data()[i] = static_cast<float>(rng.uniform());
  }
  const double flop = 2.0 * batch * n * hidden;
  std::atomic<long> total{0};
  tbb::task_arena arena(threads);
  const auto start = Clock::now();
  arena.execute([&] {
    tbb::parallel_for(0, threads, [&](int k) {
      long reps = 0;
      Matmul product;
      const auto mine = Clock::now();
      do {
        for (int r = 0; r < 20; ++r) {
          if (eigen) {
            c[k].noalias() = a[k] * b[k];
          } else {
            product.compute(view_of(a[k]), view_of(b[k]), c[k].data(), c[k].cols(), false);
          }
        }
        reps += 20;
      } while (seconds_since(mine) < 0.5);
      total += reps;
    });
  });
  const double elapsed = seconds_since(start);
  return flop * static_cast<double>(total.load()) / elapsed / 1e9;
}

double peak_rss_mb() {
  struct rusage usage {};
  ::getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
}

// Resident memory now (second field of /proc/self/statm, in pages); 0 where unavailable.
double current_rss_mb() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return 0;
  long size = 0, resident = 0;
  const int read = std::fscanf(f, "%ld %ld", &size, &resident);
  std::fclose(f);
  if (read != 2) return 0;
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

Status check_preset_and_threads(const std::string& preset, int threads) {
  if (preset != "paper" && preset != "quick" && preset != "smoke") {
    return Status::InvalidArgument("unknown preset \"" + preset + "\" (expected paper or quick)")
        .with_field("preset");
  }
  if (threads < 1 || threads > 1024) {
    return Status::InvalidArgument("--threads must be in [1, 1024]").with_field("threads");
  }
  return Status::Ok();
}

// A fresh folder under the folder for temporary files, removed with the object.
class ScratchFolder {
 public:
  static Result<ScratchFolder> create() {
    Result<std::string> base = temp_folder();
    if (!base.ok()) return base.status();
    std::string pattern = (std::filesystem::path(*base) / "phri-bench-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      return Status::IoError("cannot create a folder in " + *base);
    }
    return ScratchFolder(pattern);
  }
  ScratchFolder(ScratchFolder&& other) noexcept : path_(std::move(other.path_)) {
    other.path_.clear();
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  ScratchFolder& operator=(ScratchFolder&&) = delete;
  ~ScratchFolder() {
    if (!path_.empty()) remove_all(path_);
  }
  const std::string& path() const { return path_; }

 private:
  explicit ScratchFolder(std::string path) : path_(std::move(path)) {}
  std::string path_;
};

// EpochBenchResult::outside_share_at_cadence from epochs 2 … E.
double share_at_cadence(const std::vector<EpochSplit>& epochs, int every) {
  std::vector<double> train, without, with;
  for (size_t e = 1; e < epochs.size(); ++e) {
    train.push_back(epochs[e].train_seconds);
    (epochs[e].open_loop ? with : without).push_back(epochs[e].outside_seconds);
  }
  if (with.empty() || (every > 1 && without.empty())) return std::nan("");
  const double n = every;
  const double o0 = without.empty() ? 0 : summarize(without).median;
  const double outside = ((n - 1) * o0 + summarize(with).median) / n;
  return outside / (summarize(train).median + outside);
}

}  // namespace

double flop_per_sample_step(const TrainConfig& c, int obs_dim, int act_dim, bool complex_rc,
                            double nnz_in, double nnz_rc) {
  const double n = c.n_rc, h = c.hidden, f = c.history_dim, s = c.state_dim;
  const double o = obs_dim, a = act_dim;
  // An FCN's Linears: in→H, H→H, H→out; forward, weight gradient and input gradient, except
  // that the first layer of feat_s/feat_a skips its input gradient (reservoir states are
  // constants).
  auto fcn = [h](double in, double out, bool input_grad) {
    const double first = 2 * in * h, middle = 2 * h * h, last = 2 * h * out;
    return first * (input_grad ? 3 : 2) + (middle + last) * 3;
  };
  double linear = 0;
  linear += 2 * fcn(n, f, false);     // feat_s, feat_a
  linear += fcn(f, 2 * s, true);      // prior_s
  linear += fcn(o + f, 2 * s, true);  // enc_s
  linear += fcn(f, 2 * a, true);      // prior_a
  linear += fcn(s + f, 2 * a, true);  // policy
  linear += fcn(s + a, s, true);      // dyn
  linear += fcn(s, 3 * o, true);      // dec
  const double mac = complex_rc ? 8 : 2;
  const double per_neuron = complex_rc ? 20 : 5;
  const double reservoirs = mac * (nnz_in + nnz_rc) + per_neuron * 2 * n;
  return linear + reservoirs;
}

Result<BenchResult> run_bench(const BenchOptions& options) {
  if (Status s = check_preset_and_threads(options.preset, options.threads); !s.ok()) return s;
  if (!(options.seconds > 0) || options.seconds > 3600) {
    return Status::InvalidArgument("--seconds must be in (0, 3600]").with_field("seconds");
  }
  if (options.steps < 2 || options.steps > 100000) {
    return Status::InvalidArgument("--steps must be in [2, 100000]").with_field("steps");
  }
  Result<TrainConfig> preset = preset_config(options.preset);
  if (!preset.ok()) return preset.status();
  TrainConfig config = *preset;
  config.epochs = 100000;  // stopped by time, not by epochs
  const Result<JobData> data = random_job_data(config.batch, options.steps, options.seed);
  if (!data.ok()) return data.status();
  const double data_rss_mb = current_rss_mb();

  std::atomic<bool> stop{false};
  long measured = 0;
  Clock::time_point start;
  double elapsed = 0, cpu_start = 0, cpu_elapsed = 0;
  TrainHooks hooks;
  hooks.threads = options.threads;
  hooks.cancel = &stop;
  long done = 0;
  hooks.on_progress = [&](int, long, long, double) {
    ++done;
    if (done == kWarmupSteps) {
      start = Clock::now();
      cpu_start = process_cpu_seconds();
    } else if (done > kWarmupSteps) {
      measured = done - kWarmupSteps;
      elapsed = seconds_since(start);
      cpu_elapsed = process_cpu_seconds() - cpu_start;
      if (elapsed >= options.seconds) stop = true;
    }
  };
  Result<TrainOutcome> run = train(*data, config, options.flags, options.seed, hooks);
  if (!run.ok() && run.status().code() != Status::Code::kCancelled) return run.status();
  if (measured == 0) return Status::Internal("the benchmark took no timed step");

  // Non-zeros of the reservoirs of the model that was trained.
  const PhriModel<float> model =
      job_model<float>(model_shape(config, kObsDim, kActDim), options.flags, options.seed);
  const Reservoir& rc_s = model.rc_s();
  const Reservoir& rc_a = model.rc_a();

  BenchResult r;
  r.preset = options.preset;
  r.flags = to_string(options.flags);
  r.threads = options.threads;
  r.batch = config.batch;
  r.n_rc = config.n_rc;
  r.hidden = config.hidden;
  r.steps = measured;
  r.seconds = elapsed;
  const double steps_per_s = static_cast<double>(measured) / elapsed;
  r.sample_steps_per_s = steps_per_s * config.batch;
  r.ms_per_step = 1000.0 / steps_per_s;
  r.cpu_ms_per_step = 1000.0 * cpu_elapsed / static_cast<double>(measured);
  r.flop_per_sample_step =
      flop_per_sample_step(config, kObsDim, kActDim, options.flags.complex_rc,
                           static_cast<double>(rc_s.w_in().size() + rc_a.w_in().size()),
                           static_cast<double>(rc_s.w_rc().size() + rc_a.w_rc().size()));
  r.achieved_gflops = r.flop_per_sample_step * r.sample_steps_per_s / 1e9;
  r.gemm_gflops =
      measure_gemm_gflops(config.batch, config.n_rc, config.hidden, options.threads, false);
  r.eigen_gemm_gflops =
      measure_gemm_gflops(config.batch, config.n_rc, config.hidden, options.threads, true);
  r.gemm_efficiency = r.achieved_gflops / r.gemm_gflops;
  const CpuPeak peak = measure_cpu_peak(options.threads, 0.5);
  r.peak_isa = peak.fp32_isa;
  r.peak_fp32_gflops = peak.fp32_gflops;
  r.peak_bf16_gflops = peak.bf16_gflops;
  r.efficiency = r.achieved_gflops / r.peak_fp32_gflops;
  r.peak_rss_mb = peak_rss_mb();
  r.data_rss_mb = data_rss_mb;
  r.trajectory_steps = options.steps;
  return r;
}

nlohmann::json to_json(const BenchResult& r) {
  return {{"preset", r.preset},
          {"flags", r.flags},
          {"threads", r.threads},
          {"batch", r.batch},
          {"n_rc", r.n_rc},
          {"hidden", r.hidden},
          {"steps", r.steps},
          {"seconds", r.seconds},
          {"sample_steps_per_s", r.sample_steps_per_s},
          {"ms_per_step", r.ms_per_step},
          {"cpu_ms_per_step", r.cpu_ms_per_step},
          {"flop_per_sample_step", r.flop_per_sample_step},
          {"achieved_gflops", r.achieved_gflops},
          {"gemm_gflops", r.gemm_gflops},
          {"eigen_gemm_gflops", r.eigen_gemm_gflops},
          {"gemm_efficiency", r.gemm_efficiency},
          {"peak_isa", r.peak_isa},
          {"peak_fp32_gflops", r.peak_fp32_gflops},
          {"peak_bf16_gflops", r.peak_bf16_gflops},
          {"efficiency", r.efficiency},
          {"peak_rss_mb", r.peak_rss_mb},
          {"data_rss_mb", r.data_rss_mb},
          {"trajectory_steps", r.trajectory_steps}};
}

Result<EpochBenchResult> run_epoch_bench(const JobData& data, const EpochBenchOptions& options) {
  if (Status s = check_preset_and_threads(options.preset, options.threads); !s.ok()) return s;
  if (options.epochs < 2 || options.epochs > 1000) {
    return Status::InvalidArgument("--epochs must be in [2, 1000]").with_field("epochs");
  }
  Result<TrainConfig> preset = preset_config(options.preset);
  if (!preset.ok()) return preset.status();
  TrainConfig config = *preset;
  config.epochs = options.epochs;
  Result<ScratchFolder> state = ScratchFolder::create();
  if (!state.ok()) return state.status();

  EpochBenchResult r;
  Clock::time_point epoch_start = Clock::now(), last_step = epoch_start;
  long steps_per_epoch = 0;
  TrainHooks hooks;
  hooks.threads = options.threads;
  hooks.state_dir = state->path();
  hooks.on_progress = [&](int, long step, long per_epoch, double) {
    if (step == per_epoch) last_step = Clock::now();
    steps_per_epoch = per_epoch;
  };
  hooks.on_epoch = [&](const EpochRecord& record) {
    const Clock::time_point end = Clock::now();
    EpochSplit split;
    split.epoch = record.epoch;
    split.seconds = std::chrono::duration<double>(end - epoch_start).count();
    split.train_seconds = std::chrono::duration<double>(last_step - epoch_start).count();
    split.outside_seconds = std::chrono::duration<double>(end - last_step).count();
    split.open_loop = !record.val.rollout_obs_mse.empty();
    r.epochs.push_back(split);
    epoch_start = end;
  };
  Result<TrainOutcome> run = train(data, config, options.flags, options.seed, hooks);
  if (!run.ok()) return run.status();

  r.preset = options.preset;
  r.flags = to_string(options.flags);
  r.threads = options.threads;
  r.train_trajectories = static_cast<int>(split_indices(data, "train").size());
  r.val_trajectories = static_cast<int>(split_indices(data, "val").size());
  r.steps_per_epoch = steps_per_epoch;
  std::vector<double> shares;
  for (size_t e = 1; e < r.epochs.size(); ++e) {
    shares.push_back(r.epochs[e].outside_seconds / r.epochs[e].seconds);
  }
  r.outside_share = summarize(shares).median;
  r.val_open_loop_every = config.val_open_loop_every;
  r.outside_share_at_cadence = share_at_cadence(r.epochs, config.val_open_loop_every);
  return r;
}

nlohmann::json to_json(const EpochBenchResult& r) {
  nlohmann::json epochs = nlohmann::json::array();
  for (const EpochSplit& e : r.epochs) {
    epochs.push_back({{"epoch", e.epoch},
                      {"seconds", e.seconds},
                      {"train_seconds", e.train_seconds},
                      {"outside_seconds", e.outside_seconds},
                      {"open_loop", e.open_loop}});
  }
  return {{"preset", r.preset},
          {"flags", r.flags},
          {"threads", r.threads},
          {"train_trajectories", r.train_trajectories},
          {"val_trajectories", r.val_trajectories},
          {"steps_per_epoch", r.steps_per_epoch},
          {"epochs", epochs},
          {"outside_share", r.outside_share},
          {"val_open_loop_every", r.val_open_loop_every},
          {"outside_share_at_cadence", r.outside_share_at_cadence}};
}

}  // namespace phri
