#!/usr/bin/env python3
"""The reservoir study's memory measures (docs/reservoir-memory.md), no training.

At every reservoir point the study trained (docs/results/README.md), for RC and CRC over
reservoir seeds 0-3 at N = 1000, runs `phri reservoir --memory` and writes OUT/summary.json
(every run's numbers and the per-point means) and OUT/report.md: the measures, C's measured
cost at the same points from the committed docs/results/reservoir-*/summary.json files
(+D+A+C minus +D+A-C: test action MSE and memory-driven open-loop error at k = 30, means over
each sweep's seeds), and Spearman's rank correlation across the 7 points with its exact
permutation p.

  python3 scripts/report/reservoir_memory.py --phri build/phri --out docs/results/reservoir-memory
"""
import argparse
import itertools
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SEEDS = [0, 1, 2, 3]
N = 1000
DEFAULTS = {"rc_radius": 0.9, "rc_leak": 1.0, "rc_phase": 1.0}

# The trained points: name, knobs that differ from the defaults, and where C's cost is
# measured: (report folder, +D+A+C sweep id, +D+A-C sweep id). RC does not depend on
# rc_phase (only CRC's leak has a phase), so a phase point's -C is the -C at its radius/leak.
POINTS = [
    ("defaults", {}, ("reservoir-phase-100ep-4seeds", 1, 1)),
    ("rc_phase 0", {"rc_phase": 0.0}, ("reservoir-phase-100ep-4seeds", 7, 1)),
    ("rc_phase 0.25", {"rc_phase": 0.25}, ("reservoir-phase-100ep-4seeds", 8, 1)),
    ("rc_radius 0.5", {"rc_radius": 0.5}, ("reservoir-radius-100ep-4seeds", 10, 10)),
    ("rc_radius 0.99", {"rc_radius": 0.99}, ("reservoir-radius-100ep-4seeds", 11, 11)),
    ("rc_leak 0.3", {"rc_leak": 0.3}, ("reservoir-leak-100ep-4seeds", 9, 9)),
    ("rc_radius 0.5, rc_phase 0.25", {"rc_radius": 0.5, "rc_phase": 0.25},
     ("reservoir-combined-100ep-4seeds", 12, 10)),
]
COSTS = [("action_mse", "action MSE"), ("rollout_obs_mse_k30", "open loop k = 30")]


def git(*args):
    return subprocess.run(["git", "-C", ROOT, *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def measure(phri, kind, seed, knobs):
    cmd = [phri, "reservoir", "--memory", "--" + ("complex" if kind == "crc" else "real"),
           "--n", str(N), "--seed", str(seed)]
    for key, value in knobs.items():
        cmd += ["--" + key.replace("_", "-"), repr(value)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: {out.stderr.strip()}")
    line = json.loads(out.stdout)
    return {"kind": kind, "seed": seed, "memory_capacity": line["memory_capacity"],
            "echo_steps": line["echo_steps"], "echo_final_ratio": line["echo_final_ratio"],
            "linear_radius": line["linear_radius"], "r2": line["r2"]}


def condition_mean(summary, sweep_id, condition, metric):
    for sweep in summary["sweeps"]:
        if sweep["id"] != sweep_id:
            continue
        for row in sweep["per_condition"]:
            if row["condition"] == condition:
                return row["table"][metric]["mean"], row["n"]
    sys.exit(f"no {condition} in sweep {sweep_id}")


def c_cost(folder, plus, minus):
    path = os.path.join(ROOT, "docs", "results", folder, "summary.json")
    with open(path) as f:
        summary = json.load(f)
    out = {"report": f"docs/results/{folder}/summary.json", "plus_sweep": plus,
           "minus_sweep": minus}
    for metric, _ in COSTS:
        p, n_plus = condition_mean(summary, plus, "+D+A+C", metric)
        m, n_minus = condition_mean(summary, minus, "+D+A-C", metric)
        out[metric] = {"plus_c": p, "minus_c": m, "cost": p - m, "seeds": [n_plus, n_minus]}
    return out


def mean(values):
    return sum(values) / len(values)


def ranks(values):
    order = sorted(range(len(values)), key=lambda i: values[i])
    r = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in range(i, j + 1):
            r[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return r


def pearson(a, b):
    ma, mb = mean(a), mean(b)
    sab = sum((x - ma) * (y - mb) for x, y in zip(a, b))
    saa = sum((x - ma) ** 2 for x in a)
    sbb = sum((y - mb) ** 2 for y in b)
    return sab / math.sqrt(saa * sbb) if saa > 0 and sbb > 0 else float("nan")


def spearman(a, b):
    """rho and its exact two-sided permutation p (all n! orderings of b's ranks)."""
    ra, rb = ranks(a), ranks(b)
    rho = pearson(ra, rb)
    count = total = 0
    for perm in itertools.permutations(rb):
        total += 1
        if abs(pearson(ra, list(perm))) >= abs(rho) - 1e-12:
            count += 1
    return rho, count / total


def fmt(x, digits=3):
    if x is None:
        return "never"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}" if abs(x) < 1e-2 else f"{x:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phri", required=True, help="the phri binary")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs/results/reservoir-memory"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true",
                    help="rewrite OUT/report.md from OUT/summary.json, measuring nothing")
    args = ap.parse_args()
    if args.report_only:
        with open(os.path.join(args.out, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(args.out, "report.md"), "w") as f:
            f.write(report(summary))
        return

    tasks = [(p, kind, seed) for p in POINTS for kind in ("rc", "crc") for seed in SEEDS]
    with ThreadPoolExecutor(args.jobs) as pool:
        runs = list(pool.map(lambda t: measure(args.phri, t[1], t[2], {**DEFAULTS, **t[0][1]}),
                             tasks))
    points = []
    for i, (name, knobs, (folder, plus, minus)) in enumerate(POINTS):
        mine = runs[i * 2 * len(SEEDS):(i + 1) * 2 * len(SEEDS)]
        point = {"name": name, "knobs": {**DEFAULTS, **knobs}, "runs": mine}
        for kind in ("rc", "crc"):
            of = [r for r in mine if r["kind"] == kind]
            never = sum(r["echo_steps"] is None for r in of)
            point[kind] = {"memory_capacity": mean([r["memory_capacity"] for r in of]),
                           "memory_capacity_range": [min(r["memory_capacity"] for r in of),
                                                     max(r["memory_capacity"] for r in of)],
                           "linear_radius": mean([r["linear_radius"] for r in of]),
                           "linear_radius_above_1": sum(r["linear_radius"] > 1 for r in of),
                           "echo_never": never,
                           "echo_final_ratio_median": sorted(
                               r["echo_final_ratio"] for r in of)[len(of) // 2],
                           "echo_steps_median": sorted(
                               r["echo_steps"] if r["echo_steps"] is not None else math.inf
                               for r in of)[len(of) // 2]}
            if point[kind]["echo_steps_median"] == math.inf:
                point[kind]["echo_steps_median"] = None
        point["mc_difference"] = point["crc"]["memory_capacity"] - point["rc"]["memory_capacity"]
        point["c_cost"] = c_cost(folder, plus, minus)
        points.append(point)

    predictors = [("mc_difference", "MC(CRC) − MC(RC)", lambda p: p["mc_difference"]),
                  ("crc_memory_capacity", "MC(CRC)", lambda p: p["crc"]["memory_capacity"]),
                  ("crc_linear_radius", "ρ(J) of CRC", lambda p: p["crc"]["linear_radius"])]
    correlations = []
    for key, label, get in predictors:
        for metric, metric_label in COSTS:
            rho, p = spearman([get(q) for q in points], [q["c_cost"][metric]["cost"] for q in points])
            correlations.append({"measure": key, "cost": metric, "rho": rho, "p": p,
                                 "label": f"{label} against C's cost in {metric_label}"})

    head = git("rev-parse", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    summary = {
        "format": "phri-reservoir-memory/1",
        "command": "python3 scripts/report/reservoir_memory.py --phri PHRI --out "
                   "docs/results/reservoir-memory",
        "commit": {"sha": head, "dirty": dirty},
        "n": N, "seeds": SEEDS, "protocol": "docs/reservoir-memory.md#protocol",
        "points": points, "spearman": correlations,
    }
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
        f.write("\n")
    with open(os.path.join(args.out, "report.md"), "w") as f:
        f.write(report(summary))


def spread(s):
    """The range of each kind's MC over all points and seeds, as a phrase."""
    parts = []
    for kind, label in (("rc", "RC"), ("crc", "CRC")):
        mc = [r["memory_capacity"] for p in s["points"] for r in p["runs"] if r["kind"] == kind]
        parts.append(f"{label}'s MC runs from {min(mc):.2f} to {max(mc):.2f}")
    return ", ".join(parts)


def by_stability(s):
    """The points grouped by how many seeds' CRC has rho(J) > 1, with C's cost range in each."""
    seeds = len(s["seeds"])
    groups = [("in every seed", lambda k: k == seeds), ("in no seed", lambda k: k == 0),
              ("in some seeds", lambda k: 0 < k < seeds)]
    parts = []
    for label, keep in groups:
        of = [p for p in s["points"] if keep(p["crc"]["linear_radius_above_1"])]
        if not of:
            continue
        names = " / ".join(p["name"] for p in of)
        ranges = []
        for metric, metric_label in COSTS:
            costs = [p["c_cost"][metric]["cost"] for p in of]
            ranges.append(f"{metric_label} {min(costs):+.3f} to {max(costs):+.3f}")
        mc = [p["crc"]["memory_capacity"] for p in of]
        parts.append(f"ρ(J) > 1 {label}: {names} (MC of CRC {min(mc):.1f} to {max(mc):.1f}; "
                     f"C's cost in {', '.join(ranges)})")
    return "; ".join(parts) + "."


def report(s):
    at = s["commit"]["sha"][:7] + (" with uncommitted changes (working tree, uncommitted)"
                                   if s["commit"]["dirty"] else "")
    lines = [
        "# Reservoir memory at the study's points",
        "",
        f"The memory measures of [reservoir-memory.md](../../reservoir-memory.md) (one input, b = 0, "
        f"inputs 0.1·U[−1, 1]; MC over k = 1 … 200 from Re(h) and, for CRC, Im(h)) at every reservoir "
        f"point the study trained, N = {s['n']}, reservoir seeds {s['seeds'][0]}–{s['seeds'][-1]} "
        f"(`phri reservoir --memory`), against C's measured cost at the same points. Written by "
        f"`scripts/report/reservoir_memory.py` at {at}; every number is in `summary.json`.",
        "",
        "The probe's reservoirs are the family the knobs draw, not the trained ones: a job draws "
        "`rc_s` from its seed's stream 2 with `n_in = state_dim` (and a bias), the probe from "
        "`Rng(seed)` with one input. C's cost is +D+A+C minus +D+A-C in the test means of each "
        "sweep's seeds (sweep 1: 6 seeds, the others 4); a phase point's −C is the −C at its "
        "radius and leak, since RC has no leak phase.",
        "",
        "| point | MC RC | MC CRC | CRC − RC | ρ(J) RC | ρ(J) CRC (seeds > 1) "
        "| echo RC: steps (never); end ratio | echo CRC | C's cost: action MSE "
        "| C's cost: open loop k = 30 |",
        "|---|---:|---:|---:|---:|---:|---|---|---:|---:|",
    ]
    for p in s["points"]:
        def echo(k):
            e = p[k]
            return (f"{fmt(e['echo_steps_median'])} ({e['echo_never']}/{len(s['seeds'])}); "
                    f"{e['echo_final_ratio_median']:.2g}")
        c = p["c_cost"]
        lines.append(
            f"| {p['name']} | {fmt(p['rc']['memory_capacity'], 4)} | "
            f"{fmt(p['crc']['memory_capacity'], 4)} | {fmt(p['mc_difference'], 3)} | "
            f"{fmt(p['rc']['linear_radius'], 4)} | {fmt(p['crc']['linear_radius'], 4)} "
            f"({p['crc']['linear_radius_above_1']}/{len(s['seeds'])}) | "
            f"{echo('rc')} | {echo('crc')} | {c['action_mse']['cost']:+.3f} | "
            f"{c['rollout_obs_mse_k30']['cost']:+.3f} |")
    lines += ["", "MC and ρ(J) are means over the 4 seeds (each run's in `summary.json`), with the "
              "seeds whose CRC has ρ(J) > 1 (an unstable origin); echo: the upper median (the third "
              "of the 4 seeds in order, never counting as the longest) of the steps until the two states' distance falls below 1e-6 of its start (never: not "
              "within 20000 steps), how many seeds never got there, and the upper median of the "
              "last distance over the first. The means hide a wide spread between seeds: " + spread(s) +
              " (each run's numbers are in `summary.json`). MC carries a floor of about 0.1 (200 delays × the bias "
              "1/2000 of a squared correlation).", "",
              "By CRC's linearized radius: " + by_stability(s), "",
              "## Rank correlation across the 7 points", "",
              "| measure against cost | Spearman ρ | exact p (two-sided, 7! orderings) |",
              "|---|---:|---:|"]
    for c in s["spearman"]:
        lines.append(f"| {c['label']} | {c['rho']:+.3f} | {c['p']:.3f} |")
    lines += [
        "",
        "What this can say: whether the points where C costs most are the points where CRC's "
        "memory (or its margin over RC's) is lowest, as a rank order. What it cannot: with 7 points "
        "the exact two-sided p cannot go below 2/7! ≈ 0.0004 and a |ρ| under about 0.79 is not "
        "significant at 0.05 even before the six tests here are counted; the points are not "
        "independent draws (three share sweep 1's −C, two sweep 10's), C's cost at each point "
        "is itself a mean over 4–6 seeds with its own spread (the study's reports give the "
        "intervals), and a rank correlation says nothing of cause: the knobs move memory and "
        "everything else about the reservoir at once.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
