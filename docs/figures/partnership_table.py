#!/usr/bin/env python3
"""Renders docs/partnership.md's tables from the raw per-run results of
`cargo run --release -p pia-sim --example partnership` (PIA_JSON=...).

    python3 docs/figures/partnership_table.py docs/figures/partnership-paper-seed7.json docs/figures/partnership-pia-seed7.json
    python3 docs/figures/partnership_table.py --human docs/figures/partnership-pia-seed7.json   # docs/simulated-human.md's table

Each measure is the mean over a scenario's runs (every run weighted equally), as
`pia_sim::PartnershipSummary` computes it.
"""
import json
import math
import sys


def mean(xs):
    xs = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return sum(xs) / len(xs) if xs else float("nan")


def rows(path):
    doc = json.load(open(path))
    out = {}
    for r in doc["runs"]:
        out.setdefault(r["scenario"], []).append(r)
    return doc, out


def line(name, runs):
    p = [r["partnership"] for r in runs]
    goals = sum(r["outcome"] == "goal" for r in runs)
    coll = sum(r["outcome"] == "collision" for r in runs)
    adv = mean(x["role_fraction"][2] for x in p)
    return (
        f"| {name} | {goals}/{len(runs)} | {coll} | {mean(x['role_changes_per_min'] for x in p):.1f} "
        f"({mean(x['implicit_role_changes_per_min'] for x in p):.1f}) | {100 * adv:.0f} % | "
        f"{100 * mean(x['opposing_fraction'] for x in p):.0f} % | {100 * mean(x['speed_variance_above_cut'] for x in p):.0f} % | "
        f"{mean(x['speed_change_mps'] for x in p):.3f} | {mean(r['wrist_force_change_n'] for r in runs):.2f} |"
    )


def human(path):
    """The physical measures over each scenario's cohort (`scenarios.<name>.human`)."""
    doc, by = rows(path)
    print("| scenario | goal | speed p99 / max [m/s] | accel p99 [m/s²] | touching solids [s] | >10 cm inside | centre inside | partner distance [m] | force variance < 2 Hz | force change per 0.1 s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for scn in sorted(by):
        h = doc["scenarios"][scn]["human"]
        goals = sum(r["outcome"] == "goal" for r in by[scn])
        print(
            f"| {scn} | {goals}/{len(by[scn])} | {h['speed_p99_mps']:.2f} / {h['speed_max_mps']:.2f} | {h['accel_p99_mps2']:.2f} | "
            f"{h['contact_s']:.1f} | {100 * h['deep_fraction']:.2f} % | {h['centre_inside']} | "
            f"{h['partner_min_m']:.2f}–{h['partner_max_m']:.2f} | {100 * h['force_below_2hz']:.1f} % | {h['force_change_n']:.2f} N |"
        )


def main():
    if sys.argv[1:2] == ["--human"]:
        for path in sys.argv[2:]:
            human(path)
        return
    print("| scenario | goal | collisions | role changes per min (implied by the force) | adversarial | opposing > 1 N | speed variance > 0.5 Hz | speed change per 0.1 s [m/s] | wrist force change per 0.1 s [N] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in sys.argv[1:]:
        doc, by = rows(path)
        label = "paper" if doc["paper_strict"] else "pia"
        for scn in sorted(by):
            print(line(f"{scn}, {label}", by[scn]))


if __name__ == "__main__":
    main()
