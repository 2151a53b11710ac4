#!/usr/bin/env python3
"""Writes the figures of one scripts/bench.sh run into docs/performance.md.

Usage: report.py WORK OUT COMMIT CPU CORES BLAS TORCH_BLAS COMMAND
  WORK  the run's raw results, one JSON file per measurement (scripts/bench.sh writes them to
        $PHRI_BENCH_BUILD/bench-results)
  OUT   the Markdown file; the part between its "bench:begin" and "bench:end" markers is
        replaced and the rest kept (a missing file is created with the markers)
  COMMIT CPU CORES BLAS TORCH_BLAS COMMAND
        what the report's first lines say about the run and the machine
"""
import json, os, sys

work, out, commit, cpu, cores, blas, torch_blas, command = sys.argv[1:9]


def load(name):
    path = os.path.join(work, name)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        text = f.read().strip()
    return json.loads(text.splitlines()[-1]) if text else None


def read(name):
    with open(os.path.join(work, name)) as f:
        return f.read().strip()


def fmt(x, digits=0):
    return f"{x:,.{digits}f}"


def mark(ok):
    return "met" if ok else "**not met**"


lines = []
w = lines.append
w(f"Measured {read('date')} by `{command}` at commit `{commit}`.")
w("")
w(f"- Machine: {cpu}, {cores} cores.")
w(f"- Load (`uptime`) at the start: `{read('uptime_start')}`")
w(f"- Load at the end: `{read('uptime_end')}`")
tp = load("torch_paper.json")
if isinstance(tp.get("blas"), str) and "blas_config" in tp:
    # The library that serves torch's sgemm_, found in the process's own mappings.
    served = f"its sgemm_ comes from `{tp['blas']}`"
    if tp["blas_config"]:
        served += f" ({tp['blas_config']})"
    inherited = tp.get("openblas_coretype_inherited")
    if inherited and inherited != tp.get("openblas_coretype"):
        served += (f"; the peer dropped the inherited OPENBLAS_CORETYPE={inherited} so that "
                   "OpenBLAS picks its kernels for the CPU")
    if os.path.realpath(blas) != tp["blas"]:
        served += f" (the libblas.so.3 alternatives link points to `{blas}`)"
else:
    served = f"its libblas.so.3 resolves to `{blas}`"
w("- BLAS: phri's matrix products run on oneDNN's matmul primitive (fp32, one thread per "
  "product), everything else on Eigen; PyTorch "
  f"{tp['torch']} was built with BLAS_INFO={torch_blas}, and {served}.")
w("- Single-thread runs have OPENBLAS_NUM_THREADS = OMP_NUM_THREADS = 1; PyTorch runs right "
  "after phri at the same sizes (obs 60, act 3, state 3, batch 44), one td-AmsGrad step per "
  "time step.")
w("")

targets = []
w("### One thread: phri against PyTorch")
w("")
w("| preset | phri sample-steps/s | PyTorch sample-steps/s | ratio | phri ms/step | PyTorch ms/step |")
w("|---|---:|---:|---:|---:|---:|")
for preset in ("quick", "paper"):
    p, t = load(f"phri_{preset}.json"), load(f"torch_{preset}.json")
    ratio = p["sample_steps_per_s"] / t["sample_steps_per_s"]
    w(f"| {preset} | {fmt(p['sample_steps_per_s'])} | {fmt(t['sample_steps_per_s'])} | "
      f"{ratio:.2f}× | {p['ms_per_step']:.3f} | {t['ms_per_step']:.3f} |")
    if preset == "paper":
        targets.append(("phri ≥ 5× PyTorch at one thread (paper)", f"{ratio:.2f}×", ratio >= 5))
w("")
rounds = int(read("rounds"))
variants = load("torch_variants.json")
if variants:
    timed = (f"{tp['reservoir']}/{tp['fcn']}" if "reservoir" in tp and "fcn" in tp
             else "its default")
    w("### The PyTorch peer's variants (paper, one thread)")
    w("")
    w(f"`benchmarks/torch_reference.py --compare`: each variant (reservoir product form / FCN "
      f"mode) timed for {variants['seconds']:g} s in turn, {variants['rounds']} rounds, in one "
      f"process; the runs above and below use `{timed}`.")
    w("")
    w("| variant | median sample-steps/s | / fastest | CPU ms/step (median) | each round |")
    w("|---|---:|---:|---:|---|")
    for name, v in variants["variants"].items():
        w(f"| {name} | {fmt(v['median'])} | {v['ratio_to_fastest']:.3f} | "
          f"{v['cpu_ms_per_step_median']:.3f} | "
          f"{', '.join(fmt(x) for x in v['sample_steps_per_s'])} |")
    w("")


def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else (xs[n // 2 - 1] + xs[n // 2]) / 2


w("### Efficiency: achieved GFLOP/s against the core's physical fp32 peak")
w("")
w("The peak is measured in the same process right after the training (`phri bench`): twelve "
  "independent chains of fused multiply-adds on the widest vector registers the CPU has "
  "(bf16 dot products beside it where the CPU has them). The GEMM rates at the largest layer "
  "([B, N]·[N, H]) through oneDNN, as the model multiplies, and through Eigen are diagnostics.")
w("")
w("| preset | flop per sample-step | achieved GFLOP/s | fp32 peak GFLOP/s | bf16 peak GFLOP/s | oneDNN GEMM | Eigen GEMM | of fp32 peak | of oneDNN GEMM |")
w("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for preset in ("quick", "paper"):
    p = load(f"phri_{preset}.json")
    w(f"| {preset} | {fmt(p['flop_per_sample_step'])} | {p['achieved_gflops']:.1f} | "
      f"{p['peak_fp32_gflops']:.1f} ({p['peak_isa']}) | {p['peak_bf16_gflops']:.1f} | "
      f"{p['gemm_gflops']:.1f} | {p['eigen_gemm_gflops']:.1f} | {p['efficiency']:.3f} | "
      f"{p['gemm_efficiency']:.3f} |")
w("")
# Every single-thread paper run of this report measures efficiency against its own peak probe:
# the run above and each round's lone run below. The target is checked on their median, as
# the other targets are on the rounds'.
paper_runs = [load("phri_paper.json")] + [load(f"phri_alone_{r}.json") for r in range(1, rounds + 1)]
efficiencies = [run["efficiency"] for run in paper_runs]
w(f"Paper preset, every single-thread phri run of this report (the run above, then each "
  f"round's lone run below), achieved over its own fp32 peak: "
  f"{', '.join(f'{e:.3f}' for e in efficiencies)}; median {median(efficiencies):.3f}.")
w("")
targets.append(("phri ≥ 0.45 of the physical fp32 peak at one thread (paper, median)",
                f"{median(efficiencies):.3f}", median(efficiencies) >= 0.45))

def alone_and_pair(name, r):
    alone = load(f"{name}_alone_{r}.json")["sample_steps_per_s"]
    pair = sum(load(f"{name}_pair_{r}_{i}.json")["sample_steps_per_s"] for i in range(2))
    return alone, pair


w("### The whole 2-core machine: one process alone, then two at once (paper)")
w("")
w(f"{rounds} rounds, each one process alone and then two at once, phri then PyTorch; "
  "sample-steps per second, the two processes summed.")
w("")
w("| round | phri alone | 2 phri | ratio | PyTorch alone | 2 PyTorch | ratio | 2 phri / 2 PyTorch |")
w("|---:|---:|---:|---:|---:|---:|---:|---:|")
p_ratio, t_ratio, machine = [], [], []
for r in range(1, rounds + 1):
    pa, pp = alone_and_pair("phri", r)
    ta, tp = alone_and_pair("torch", r)
    p_ratio.append(pp / pa)
    t_ratio.append(tp / ta)
    machine.append(pp / tp)
    w(f"| {r} | {fmt(pa)} | {fmt(pp)} | {pp / pa:.2f} | {fmt(ta)} | {fmt(tp)} | {tp / ta:.2f} | "
      f"{pp / tp:.2f}× |")
w(f"| median | | | {median(p_ratio):.2f} | | | {median(t_ratio):.2f} | {median(machine):.2f}× |")
w("")
targets.append(("2 phri ≥ 5× 2 PyTorch processes (whole machine, median)",
                f"{median(machine):.2f}×", median(machine) >= 5))
# Three decimals for the 1.8× targets, so that a median just below 1.8 does not read as 1.80.
targets.append(("2 concurrent phri bench ≥ 1.8× one (median)", f"{median(p_ratio):.3f}×",
                median(p_ratio) >= 1.8))
serve = [(load(f"serve_1_{r}.json"), load(f"serve_2_{r}.json")) for r in range(1, rounds + 1)]
if all(s1 and s2 for s1, s2 in serve):
    w("### Sweep throughput of the server executor (phri serve --jobs 1 against --jobs 2)")
    w("")
    w("One sweep of 4 jobs (quick preset, 8 epochs, conditions +D+A+C and −D−A−C × seeds 0, "
      "1) on the default simulated dataset (11/3/3 trajectories per condition × 900 steps), "
      f"timed from the sweep's submission until all its jobs succeeded; {rounds} rounds of "
      "1 slot, then 2.")
    w("")
    w("| round | 1 slot: seconds | runs per hour | 2 slots: seconds | runs per hour | 2 slots / 1 |")
    w("|---:|---:|---:|---:|---:|---:|")
    ratios = []
    for r, (s1, s2) in enumerate(serve, 1):
        ratios.append(s2["runs_per_hour"] / s1["runs_per_hour"])
        w(f"| {r} | {s1['seconds']:.1f} | {s1['runs_per_hour']:.0f} | {s2['seconds']:.1f} | "
          f"{s2['runs_per_hour']:.0f} | {ratios[-1]:.2f} |")
    w(f"| median | | | | | {median(ratios):.2f} |")
    targets.append(("phri serve --jobs 2 ≥ 1.8× --jobs 1 (runs per hour, median)",
                    f"{median(ratios):.3f}×", median(ratios) >= 1.8))
    w("")


def iso_seconds(text):
    from datetime import datetime
    return datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()


def protocol_section():
    """The paper protocol's wall time, extrapolated from the 8-job sample through phri serve."""
    wall, sweep = load("protocol_wall.json"), load("protocol_sweep.json")
    jobs, dataset = load("protocol_jobs.json"), load("protocol_dataset.json")
    if not (wall and sweep and jobs and dataset):
        return
    epochs, slots = sweep["config"]["epochs"], 2
    seeds, full_epochs = 20, 100
    w("### The paper's protocol through phri serve (wall time)")
    w("")
    w(f"A real sample of the protocol: one sweep of the 8 conditions × 1 seed × {epochs} epochs "
      f"(preset {sweep['preset']}) on the default simulated dataset, {slots} executor slots, with "
      "validation, open-loop metrics, test evaluation, latents and checkpoints as in any "
      f"sweep; {wall['seconds']:.1f} s from submission until every job had succeeded. Each "
      f"job's time is split into its epochs (the sum of their wall times) and the rest (start, "
      f"test evaluation, latents, checkpoint); the protocol's job = the rest + "
      f"{full_epochs}/{epochs} × the epochs, and the protocol = {seeds} seeds × the 8 jobs "
      f"over {slots} busy slots.")
    w("")
    w("| job | condition | wall s | epochs s | rest s | s per epoch | protocol job min |")
    w("|---:|---|---:|---:|---:|---:|---:|")
    total, epoch_times = 0.0, []
    for j in sorted(jobs["items"], key=lambda j: j["id"]):
        m = load(f"protocol_metrics_{j['id']}.json")
        job_wall = iso_seconds(j["finished_at"]) - iso_seconds(j["started_at"])
        in_epochs = sum(e["seconds"] for e in m["epochs"])
        rest = job_wall - in_epochs
        full = rest + full_epochs / epochs * in_epochs
        total += full
        epoch_times += [e["seconds"] for e in m["epochs"]]
        w(f"| {j['id']} | {j['condition']} | {job_wall:.1f} | {in_epochs:.1f} | {rest:.1f} | "
          f"{in_epochs / len(m['epochs']):.2f} | {full / 60:.1f} |")
    hours = seeds * total / slots / 3600
    w("")
    w(f"**Protocol (8 conditions × {seeds} seeds × {full_epochs} epochs) on this machine: "
      f"{hours:.2f} h** with {slots} slots.")
    targets.append(("the paper protocol's wall time ≤ 3 h (2 slots)", f"{hours:.2f} h",
                    hours <= 3))
    w("")


def epoch_split_section():
    """A real job's epochs split by phri bench --data: training steps against the rest."""
    runs = [(r, load(f"epochs_alone_{r}.json"), [load(f"epochs_pair_{r}_{i}.json") for i in range(2)])
            for r in range(1, rounds + 1)]
    runs = [(r, a, p) for r, a, p in runs if a and all(p)]
    if not runs:
        return
    first = runs[0][1]
    n_epochs = len(first["epochs"])
    w("### Per-epoch work outside the training steps")
    w("")
    w(f"`phri bench --data` trains a real job ({first['preset']} preset, {first['flags']}, "
      f"{n_epochs} epochs) on the default simulated dataset ({first['train_trajectories']} "
      f"training trajectories, {first['steps_per_epoch']} optimizer steps an epoch; "
      f"{first['val_trajectories']} validation trajectories) and splits each epoch's wall time "
      "at its last optimizer step: the training steps, and the rest (validation, with its "
      "open-loop metrics where the cadence asks for them, then the resume state written). "
      "Epoch 1, which also builds the model, is left out. "
      f"{len(runs)} rounds of one process alone, then two at once (the protocol's 2 slots).")
    w("")
    w("| round | alone: training s | outside s (no open loop / open loop) | share at cadence | "
      "2 at once: training s | outside s (no open loop / open loop) | shares at cadence |")
    w("|---:|---:|---:|---:|---:|---:|---|")

    def later(run, key, open_loop=None):
        xs = [e[key] for e in run["epochs"][1:]
              if open_loop is None or e.get("open_loop", True) == open_loop]
        return median(xs) if xs else float("nan")

    def outside(run):
        return f"{later(run, 'outside_seconds', False):.3f} / {later(run, 'outside_seconds', True):.3f}"

    def share(run):
        x = run.get("outside_share_at_cadence")
        return run["outside_share"] if x is None else x

    pair_shares = []
    for r, alone, pair in runs:
        pair_shares += [share(p) for p in pair]
        w(f"| {r} | {later(alone, 'train_seconds'):.2f} | {outside(alone)} | "
          f"{100 * share(alone):.1f}% | "
          f"{median([later(p, 'train_seconds') for p in pair]):.2f} | "
          f"{' ; '.join(outside(p) for p in pair)} | "
          f"{', '.join('%.1f%%' % (100 * share(p)) for p in pair)} |")
    alone_share = median([share(a) for _, a, _ in runs])
    pair_share = median(pair_shares)
    every = first.get("val_open_loop_every", 1)
    w("")
    w(f"The share at cadence is what a run with the open-loop validation every {every} epochs "
      "spends outside its training steps: from the medians of the training time t, the "
      "outside time without the open loop o₀ and with it o₁, "
      f"((n − 1)·o₀ + o₁)/n ÷ (t + ((n − 1)·o₀ + o₁)/n) with n = {every}. Median share: "
      f"{100 * alone_share:.1f}% alone, {100 * pair_share:.1f}% with two jobs at once.")
    w("")
    targets.append(("per-epoch work outside the training steps ≤ 8% at the default cadence "
                    "(2 at once, median)", f"{100 * pair_share:.1f}%", pair_share <= 0.08))


protocol_section()
epoch_split_section()
rss = {t: load(f"rss_{t}.json") for t in (400, 800)}
w("### Memory of one paper-preset job against trajectory length")
w("")
w("| T (steps per trajectory) | peak RSS MB | resident before training MB | staged data on disk MB | peak − resident before MB |")
w("|---:|---:|---:|---:|---:|")


def staged_mb(r):
    # 44 trajectories × T × (60 + 3) normalized float32 values, in the job's scratch file.
    return r["batch"] * r["trajectory_steps"] * 63 * 4 / 2**20


for t, r in rss.items():
    w(f"| {t} | {r['peak_rss_mb']:.1f} | {r['data_rss_mb']:.1f} | {staged_mb(r):.1f} | "
      f"{r['peak_rss_mb'] - r['data_rss_mb']:.1f} |")
a, b = rss[400], rss[800]
change = b["peak_rss_mb"] / a["peak_rss_mb"] - 1
own = (b["peak_rss_mb"] - b["data_rss_mb"]) / (a["peak_rss_mb"] - a["data_rss_mb"]) - 1
w("")
w(f"Doubling T changes peak RSS by {100 * change:+.1f}% "
  f"({b['peak_rss_mb'] - a['peak_rss_mb']:+.1f} MB), and what train() adds on top of the "
  f"resident size before it by {100 * own:+.1f}%. The data is staged once, normalized, in a "
  f"scratch file ({staged_mb(b) - staged_mb(a):+.1f} MB more on disk at 2T) and read "
  "64 steps at a time; the training state (model, optimizer, step buffers) does not depend "
  "on T, since gradients never flow through time and no activations are kept per step. Most "
  "of the peak comes from building the model before the first step (the reservoirs' "
  "spectral radius by dense eigenvalue solves over N × N complex doubles, 16 MB at "
  "N = 1000).")
targets.append(("peak RSS: doubling T changes it by < 5%", f"{100 * change:+.1f}%",
                abs(change) < 0.05))
targets.append(("what train() adds to RSS does not grow with T (≤ +5% at 2T)",
                f"{100 * own:+.1f}%", own <= 0.05))
w("")
w("### Targets")
w("")
w("| target | measured | |")
w("|---|---:|---|")
for name, value, ok in targets:
    w(f"| {name} | {value} | {mark(ok)} |")
w("")
w("### Microbenchmarks (Google Benchmark, one thread)")
w("")
w("| benchmark | time per iteration | rate |")
w("|---|---:|---|")
for name in ("fcn_bench", "optimizer_bench", "reservoir_bench"):
    with open(os.path.join(work, f"micro_{name}.json")) as f:
        data = json.load(f)
    for bm in data["benchmarks"]:
        rate = []
        if "GFLOPS" in bm:
            rate.append(f"{bm['GFLOPS']:.1f} GFLOP/s")
        if "bytes_per_second" in bm:
            rate.append(f"{bm['bytes_per_second'] / 1e9:.1f} GB/s")
        if "items_per_second" in bm:
            rate.append(f"{bm['items_per_second'] / 1e6:.1f} M items/s")
        w(f"| {bm['name']} | {bm['real_time']:.1f} {bm['time_unit']} | {', '.join(rate)} |")

body = "\n".join(lines) + "\n"
begin, end = "<!-- bench:begin -->", "<!-- bench:end -->"
if os.path.exists(out):
    with open(out) as f:
        doc = f.read()
else:
    doc = "# Performance\n\n" + begin + "\n" + end + "\n"
if begin not in doc or end not in doc:
    doc = doc.rstrip("\n") + "\n\n" + begin + "\n" + end + "\n"
head, rest = doc.split(begin, 1)
_, tail = rest.split(end, 1)
with open(out, "w") as f:
    f.write(head + begin + "\n" + body + end + tail)
