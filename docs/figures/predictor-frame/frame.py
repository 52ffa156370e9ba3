#!/usr/bin/env python3
"""Which frame is the target in? (docs/predictor-ablation.md, "The target's frame").

The windows' future force is each future tick's human force at frame C in that tick's
own base frame (`human_force_c` of /pia/diagnostics). Expressed instead in the base
frame at the window's last tick t, it is rotated by the robot's own turn since t,
Δψ_k = ψ(t + k) − ψ(t) (the odometry's yaw). This reads a cohort's recordings with the
MCAP project's `mcap` reader and Python `rosbags`' CDR decoder (no pia code) and
measures, at 1 s (k = 10) and 0.5 s (k = 5), per volunteer (each run's ticks averaged,
a volunteer's runs averaged, then the mean and the geometric mean over volunteers):
|Δψ|, the gap between the two frames' targets |F_own − F_t|, and persistence's error
in each frame, |F(t + k) − F(t)|.

    target/ci-python/bin/python docs/figures/predictor-frame/frame.py RUNS_DIR > frame.json
"""
import glob
import json
import math
import os
import sys
from collections import defaultdict

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_HUMBLE)
ODOM = "/mobile_base_controller/odom"


def yaw(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def run_series(path):
    diag, odom = [], []
    with open(path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(topics=["/pia/diagnostics", ODOM]):
            if ch.topic == ODOM:
                o = TS.deserialize_cdr(m.data, "nav_msgs/msg/Odometry")
                odom.append((m.log_time, yaw(o.pose.pose.orientation)))
            else:
                d = json.loads(TS.deserialize_cdr(m.data, "std_msgs/msg/String").data)
                if d.get("human_force_c") is not None:
                    diag.append((m.log_time, d["human_force_c"]))
    odom.sort()
    # Each tick's yaw: the newest odometry at or before it (both come at 10 Hz).
    out, j = [], 0
    for t, f in sorted(diag, key=lambda x: x[0]):
        while j + 1 < len(odom) and odom[j + 1][0] <= t:
            j += 1
        if odom and odom[j][0] <= t:
            out.append((f, odom[j][1]))
    return out


def measures(series, k):
    rows = []
    for i in range(len(series) - k):
        (f0, y0), (fk, yk) = series[i], series[i + k]
        dpsi = math.atan2(math.sin(yk - y0), math.cos(yk - y0))
        c, s = math.cos(dpsi), math.sin(dpsi)
        ft = (c * fk[0] - s * fk[1], s * fk[0] + c * fk[1])
        rows.append((abs(math.degrees(dpsi)), math.hypot(ft[0] - fk[0], ft[1] - fk[1]),
                     math.hypot(fk[0] - f0[0], fk[1] - f0[1]), math.hypot(ft[0] - f0[0], ft[1] - f0[1])))
    return rows


def main(runs_dir):
    files = sorted(glob.glob(os.path.join(runs_dir, "*.mcap")))
    names = ["abs_turn_deg", "frame_gap_n", "persistence_own_frame_n", "persistence_frame_at_t_n"]
    result = {"what": __doc__.split("\n\n")[0], "runs_dir": runs_dir, "runs": len(files),
              "command": "target/ci-python/bin/python docs/figures/predictor-frame/frame.py RUNS_DIR > docs/figures/predictor-frame/frame.json",
              "machine": "this project's 2-core machine (Python mcap 1.6.0, rosbags 0.11.9)", "date": "2026-12-25",
              "horizons": {}}
    series = {f: run_series(f) for f in files}
    for k in (5, 10):
        per_vol = defaultdict(list)
        for f, s in series.items():
            rows = measures(s, k)
            if rows:
                vol = os.path.basename(f).split("_")[2]
                per_vol[vol].append([sum(r[j] for r in rows) / len(rows) for j in range(4)])
        vols = {v: [sum(r[j] for r in runs) / len(runs) for j in range(4)] for v, runs in per_vol.items()}
        mean = {n: sum(v[j] for v in vols.values()) / len(vols) for j, n in enumerate(names)}
        # Persistence's error in the frame at t against its own frame, over volunteers.
        ratio = math.exp(sum(math.log(v[3] / v[2]) for v in vols.values()) / len(vols))
        result["horizons"][f"{k / 10:.1f} s"] = {
            "volunteers": len(vols),
            "mean_over_volunteers": {n: round(x, 3) for n, x in mean.items()},
            "persistence_frame_at_t_over_own_frame_geometric_mean": round(ratio, 4),
            "volunteers_where_frame_at_t_is_easier_for_persistence": sum(v[3] < v[2] for v in vols.values()),
            "per_volunteer": {v: dict(zip(names, (round(x, 3) for x in vals))) for v, vals in sorted(vols.items())},
        }
    json.dump(result, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
