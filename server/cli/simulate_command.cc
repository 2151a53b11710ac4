// phri simulate: writes a rope rotation/swinging dataset (docs/formats.md#dataset-folder folder)
// and prints a per-condition summary table.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/exit_code.h"
#include "phri/dataset.h"
#include "phri/rope_simulator.h"

namespace phri::cli {
namespace {

struct SimulateArgs {
  std::string out;
  uint64_t seed = 1;
  std::vector<int> per_condition{11, 3, 3};
  int steps = 900;
  std::string stance = "random";
  std::string name = "rope";
  bool force = false;
  bool quiet = false;
};

// A folder we may fill: absent, empty, or (with --force) anything but a file.
Status check_output_dir(const std::string& dir, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return Status::Ok();
  if (!fs::is_directory(dir, ec))
    return Status::InvalidArgument(dir + ": exists and is not a folder");
  if (!force && !fs::is_empty(dir, ec)) {
    return Status::InvalidArgument(dir + ": folder is not empty (use --force to write into it)");
  }
  return Status::Ok();
}

// Progress on stderr once the run takes more than a moment: a live counter on a terminal,
// else a line at every quarter.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) == 1) {}
  void operator()(int done, int total) {
    if (quiet_) return;
    const double s = std::chrono::duration<double>(Clock::now() - start_).count();
    if (s < 1.0 && done < total) return;
    if (!shown_ && done == total && s < 1.0) return;
    shown_ = true;
    if (tty_) {
      std::fprintf(stderr, "\rsimulating trajectory %d/%d (%.1f s)%s", done, total, s,
                   done == total ? "\n" : "");
    } else if (4 * done / total != 4 * (done - 1) / total) {
      std::fprintf(stderr, "simulated %d/%d trajectories (%.1f s)\n", done, total, s);
    }
  }
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  using Clock = std::chrono::steady_clock;
  bool quiet_, tty_, shown_ = false;
  Clock::time_point start_ = Clock::now();
};

void print_summary(const RopeSimulation& sim, RopeStance stance, const std::string& out,
                   double seconds) {
  const Dataset& d = sim.dataset;
  const auto rows = d.trajectories.empty() ? 0 : d.trajectories[0].obs.rows();
  std::printf(
      "wrote %s: %zu trajectories × %ld steps (dt %.4f s, obs_dim %d, act_dim %d, stance %s) in "
      "%.1f s\n\n",
      out.c_str(), d.trajectories.size(), static_cast<long>(rows), d.dt, d.obs_dim, d.act_dim,
      stance_name(stance), seconds);
  std::printf("%-22s %5s %14s %11s %13s %16s\n", "condition", "trajs", "speed(turns/s)",
              "tension(N)", "wrist amp(m)", "wrist period(s)");
  for (const ConditionSummary& c : summarize_conditions(sim)) {
    std::printf("%-22s %5d %14.3f %11.2f %13.3f %16.3f\n", c.condition.c_str(), c.trajectories,
                c.robot_speed, c.rope_tension, c.wrist_amplitude, c.wrist_period);
  }
  std::printf(
      "\nspeed: mean |robot velocity|; tension: mean rope tension at the arm tip; wrist: the\n"
      "active wrist's RMS distance from its mean (y-z plane) and its dominant period.\n");
}

int run_simulate(const SimulateArgs& a) {
  if (a.per_condition.size() != 3) {
    return exit_code_for(
        Status::InvalidArgument("--per-condition takes three counts TRAIN,VAL,TEST, e.g. 11,3,3"));
  }
  Result<RopeStance> stance = parse_stance(a.stance);
  if (!stance.ok()) {
    return exit_code_for(Status::InvalidArgument("--" + stance.status().message()));
  }
  if (Status s = check_output_dir(a.out, a.force); !s.ok()) return exit_code_for(s);
  SimulationOptions o;
  o.seed = a.seed;
  o.train = a.per_condition[0];
  o.val = a.per_condition[1];
  o.test = a.per_condition[2];
  o.steps = a.steps;
  o.stance = *stance;
  o.name = a.name;
  Progress progress(a.quiet);
  auto sim = simulate_rope(o, [&](int done, int total) { progress(done, total); });
  if (!sim.ok()) return exit_code_for(sim.status());
  if (Status s = write_dataset(sim->dataset, a.out); !s.ok()) return exit_code_for(s);
  print_summary(*sim, o.stance, a.out, progress.seconds());
  return 0;
}

}  // namespace

void register_simulate(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Simulate the rope rotation/swinging experiment (8 conditions) and write a dataset "
      "folder (manifest.json + one CSV per trajectory, docs/formats.md#dataset-folder)");
  cmd->add_option("--out", args->out, "Output folder (created; must be empty unless --force)")
      ->required();
  cmd->add_option("--seed", args->seed, "Dataset seed: every number follows from it")
      ->capture_default_str();
  cmd->add_option("--per-condition", args->per_condition,
                  "Trajectories per condition for train,val,test")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--steps", args->steps, "Control steps (30 Hz) per trajectory, 2..100000")
      ->capture_default_str();
  cmd->add_option("--stance", args->stance,
                  "Where the human stands across the robot's plane: random (uniform in "
                  "±0.2 m, whatever the arm), arm (off to the side of the active hand) or "
                  "centered")
      ->check(CLI::IsMember({"random", "arm", "centered"}))
      ->capture_default_str();
  cmd->add_option("--name", args->name, "Dataset name in the manifest")->capture_default_str();
  cmd->add_flag("--force", args->force, "Write into a non-empty output folder");
  cmd->add_flag("--quiet", args->quiet, "No progress on stderr");
  cmd->callback([args, exit_code] { *exit_code = run_simulate(*args); });
}

}  // namespace phri::cli
