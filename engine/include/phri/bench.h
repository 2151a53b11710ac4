// Training throughput of the real step loop (phri bench): train() on random data of a preset's
// shapes (obs 60, act 3, state 3, one batch of the preset's size), timed after warm-up, against
// the core's physical fp32 peak (phri/cpu_peak.h) measured in the same run, with the GEMM rate
// at the model's largest layer shape (oneDNN, as the model multiplies, and Eigen) beside it;
// and a real job's epochs split into their training steps and the rest (phri bench --data).
// Not thread-safe (one benchmark at a time per process).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "phri/job_data.h"
#include "phri/status.h"
#include "phri/train_config.h"

namespace phri {

struct BenchOptions {
  std::string preset = "paper";  // paper | quick (smoke allowed for tests)
  int threads = 1;
  double seconds = 5;  // measured time after warm-up
  int steps = 400;     // time steps per random trajectory
  Flags flags;
  uint64_t seed = 1;
};

struct BenchResult {
  std::string preset;
  std::string flags;
  int threads = 1;
  int batch = 0;
  int n_rc = 0;
  int hidden = 0;
  long steps = 0;                   // time steps measured
  double seconds = 0;               // their wall time
  double sample_steps_per_s = 0;    // trajectories × time steps per second
  double ms_per_step = 0;           // one optimizer step (the whole batch)
  double cpu_ms_per_step = 0;       // CPU time of the process per step (all its threads)
  double flop_per_sample_step = 0;  // from the layer shapes, see flop_per_sample_step()
  double achieved_gflops = 0;       // flop_per_sample_step × sample_steps_per_s
  double gemm_gflops = 0;           // the model's GEMM (oneDNN) [B, N]·[N, H], `threads` at once
  double eigen_gemm_gflops = 0;     // the same product through Eigen
  double gemm_efficiency = 0;       // achieved / gemm (a diagnostic)
  std::string peak_isa;             // the registers of the fp32 peak probe
  double peak_fp32_gflops = 0;      // FMA chains, `threads` at once
  double peak_bf16_gflops = 0;      // bf16 dot chains; 0 where the CPU has none
  double efficiency = 0;            // achieved / peak_fp32
  double peak_rss_mb = 0;           // of the process
  double data_rss_mb = 0;           // resident before training (the data is staged on disk)
  int trajectory_steps = 0;         // T of the random trajectories
};

// Floating-point operations of one trajectory's time step: forward and backward (weight and,
// where computed, input gradient) of every Linear at 2·in·out each, plus the reservoir updates
// (a complex multiply-add is 8, a real one 2, and per neuron 20 (CRC) or 5 (RC) for bias,
// activation and leak). nnz_in/nnz_rc: non-zeros per reservoir, summed over rc_s and rc_a.
double flop_per_sample_step(const TrainConfig& config, int obs_dim, int act_dim, bool complex_rc,
                            double nnz_in, double nnz_rc);

// Runs the benchmark. InvalidArgument for an unknown preset, threads < 1, seconds <= 0 or
// steps outside [2, 100000].
Result<BenchResult> run_bench(const BenchOptions& options);

// The one-line JSON of phri bench.
nlohmann::json to_json(const BenchResult& result);

// phri bench --data: a real job's epochs on a dataset, each split into its training steps and
// the rest (validation with its open-loop metrics, then the resume state written).
struct EpochBenchOptions {
  std::string preset = "paper";
  int threads = 1;
  int epochs = 3;
  Flags flags;
  uint64_t seed = 1;
};

struct EpochSplit {
  int epoch = 0;               // 1-based
  double seconds = 0;          // from the end of the epoch before (for epoch 1: the call)
  double train_seconds = 0;    // from there to the epoch's last optimizer step
  double outside_seconds = 0;  // from that step until the epoch's resume state was written
  bool open_loop = false;      // the epoch's validation measured the open-loop errors
};

struct EpochBenchResult {
  std::string preset;
  std::string flags;
  int threads = 1;
  int train_trajectories = 0;
  int val_trajectories = 0;
  long steps_per_epoch = 0;  // optimizer steps
  std::vector<EpochSplit> epochs;
  double outside_share = 0;  // median over epochs 2 … E of outside / seconds
  // The share over a run at the config's cadence (one open-loop validation every n =
  // val_open_loop_every epochs): from the medians over epochs 2 … E of the training time t,
  // the outside time without the open loop o₀ and with it o₁,
  // ((n − 1)·o₀ + o₁) / n ÷ (t + ((n − 1)·o₀ + o₁) / n). NaN unless both kinds were measured.
  int val_open_loop_every = 1;
  double outside_share_at_cadence = 0;
};

// Trains options.epochs epochs of the job (data, preset, flags, seed) with its resume state in a
// scratch folder (removed after) and times each epoch from the training hooks. Epoch 1 also
// holds building the model, so the share leaves it out. InvalidArgument for an unknown preset,
// threads outside [1, 1024] or epochs outside [2, 1000].
Result<EpochBenchResult> run_epoch_bench(const JobData& data, const EpochBenchOptions& options);

// The one-line JSON of phri bench --data.
nlohmann::json to_json(const EpochBenchResult& result);

}  // namespace phri
