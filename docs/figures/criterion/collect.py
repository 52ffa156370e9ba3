#!/usr/bin/env python3
"""Collects criterion's estimates (target/criterion/*/new/estimates.json) of the force
model's `step` bench and the lab's `sim` bench into one file, with what the sim bench
printed (the run's simulated duration and messages, the MCAP's bytes), the recordings'
file throughput test's figures and the timed `pia simulate` of the preliminary round.

    python3 docs/figures/criterion/collect.py BENCH_LOG > docs/figures/criterion/criterion.json
"""
import datetime
import json
import os
import platform
import re
import subprocess
import sys

BENCHES = [
    "controller_step_666_beams_planner_cached",
    "controller_step_666_beams_planner_cached_no_map_walls",
    "controller_step_666_beams_planner_cached_paper_strict",
    "perception_666_beams",
    "controller_step_with_replan",
    "controller_step_points_no_map",
    "simulate/exp6_baseline_run_no_sink",
    "record/exp6_run_to_mcap_in_memory",
]


def main(log_path):
    log = open(log_path, errors="replace").read()
    out = {}
    for name in BENCHES:
        e = json.load(open(os.path.join("target", "criterion", name, "new", "estimates.json")))
        # criterion's typical time, the one it prints: the slope where it sampled linearly, else the mean.
        t = e.get("slope") or e["mean"]
        out[name] = {"typical_ns": t["point_estimate"], "ci95_ns": [t["confidence_interval"]["lower_bound"],
                                                                   t["confidence_interval"]["upper_bound"]],
                     "estimate": "slope" if e.get("slope") else "mean", "mean_ns": e["mean"]["point_estimate"]}
    run = re.search(r"exp6 baseline run: ([\d.]+) simulated s, (\d+) messages", log)
    mcap = re.search(r"recorded MCAP: (\d+) bytes", log)
    sim = out["simulate/exp6_baseline_run_no_sink"]
    sim["simulated_s"], sim["messages"] = float(run.group(1)), int(run.group(2))
    sim["real_time_factor"] = sim["simulated_s"] / (sim["typical_ns"] * 1e-9)
    rec = out["record/exp6_run_to_mcap_in_memory"]
    rec["bytes"] = int(mcap.group(1))
    rec["mib_per_s"] = rec["bytes"] / (rec["typical_ns"] * 1e-9) / 2**20
    thr = re.search(r"typical run: (\d+) s, (\d+) messages, ([\d.]+) MB file.*?to a file: [\d.]+ s = (\d+) MB/s.*?"
                    r"read \+ decode all: [\d.]+ s = (\d+) MB/s", log, re.S)
    out["recording_600s_run_file"] = {"run_s": int(thr.group(1)), "messages": int(thr.group(2)),
                                      "file_mb": float(thr.group(3)), "write_mb_per_s": int(thr.group(4)),
                                      "read_decode_mb_per_s": int(thr.group(5)),
                                      "command": "cargo test -p pia-recordings --release --test it -- --ignored --nocapture throughput"}
    sim_cli = re.search(r"pia simulate 13 x 3: ([\d.]+) s wall, (\d+) runs", log)
    out["pia_simulate_13x3"] = {"wall_s": float(sim_cli.group(1)), "runs": int(sim_cli.group(2)),
                                "command": "target/release/pia simulate --scenario 6 --volunteers 13 --runs 3 --out DIR"}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True,
                         text=True).stdout.strip()
    doc = {
        "command": "docs/figures/criterion/run.sh (cargo bench -p pia-forcemodel --bench step; cargo bench -p pia-sim --bench sim; the recordings' throughput test; a timed pia simulate)",
        "date": datetime.date.today().isoformat(),
        "machine": {"cpus": os.cpu_count(), "cpu": cpu, "kernel": platform.release()},
        "commit": commit,
        "benches": out,
    }
    json.dump(doc, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
