#!/usr/bin/env python3
"""What would inputs a robot has (and one it does not) tell a forecaster of the next second?

The issue's inputs beyond the window's twelve scalars, measured before any is built into
the window layout: the tuned ridge pia's verdict is measured against (`LinearFeatures::
History`: the 20 past forces relative to the last, the last, every scalar of the 20 frames,
a constant; the future force minus the last one; λ per window on the validation
volunteers' 1 s MAE, each run weighted equally), refitted here in numpy on the same
windows (pia's own `windows.bin`), the same folds and validation rotations (`cv.json`'s
plan), with each candidate's 20 frames added:

  partner   the person's position in the robot's base frame (`/pia/human_pose`, which a
            TIAGo has from its leg tracker or a motion-capture system), 2 per frame
  route     the robot's own plan: its waypoint in the base frame and the plan's remaining
            length (`/pia/diagnostics`' `waypoint` and `path`), 3 per frame
  oracle    the route the pair took, read from the whole run (for each decision point the
            option whose via point the base passed nearest): the next via point of it not
            yet passed (the goal after the last) in the base frame, 2 per frame. Known
            to no robot: it bounds what route knowledge could give a linear forecaster

Each variant's error is scored per held-out volunteer (a run's windows averaged, a
volunteer's runs averaged, then over the three rotations), its skill against the plain
ridge = 1 − exp(mean over volunteers of ln(MAE / MAE_ridge)), with its 95 % interval by
bootstrap over volunteers and the folds it wins. The plain ridge's per-volunteer errors
are checked against `cv.json`'s `linear`: the replication is reported.

Reads with no pia code: numpy, the MCAP project's `mcap` and Python `rosbags`.

    target/ci-python/bin/python docs/figures/predictor-inputs/inputs.py [--mlp] WINDOWS_DIR RUNS_DIR CV_JSON > inputs.json

`--table inputs.json` prints the table `docs/predictor-ablation.md` quotes (its test checks it).

With `--mlp`, the same with a non-linear forecaster: a one-hidden-layer network (pia's
MLP baseline's size, 120 ReLU units, Adam with weight decay, up to 25 epochs, the epoch
kept on the validation volunteers), trained here in numpy with and without the inputs
(its gain over the plain MLP is the inputs' worth to it).
"""
import json
import math
import os
import struct
import sys
import zlib
from bisect import bisect_right
from collections import defaultdict

try:  # the measurement needs them; `--table` does not
    import numpy as np
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    TS = get_typestore(Stores.ROS2_HUMBLE)
except ImportError:
    np = None
PAST, HORIZON, NS = 20, 10, 12
GRID = [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1]  # pia_training::RIDGE_GRID
MIN_STD = 1e-6
POSE = slice(8, 12)  # pose_x, pose_y, pose_cos_yaw, pose_sin_yaw
DECISIONS = [  # scenarios/exp6.toml's decision points: option -> its via point
    {"left": (2.6, 4.85), "middle": (2.6, 2.85), "right": (2.6, 0.85)},
    {"left": (5.2, 4.85), "middle": (5.2, 2.85), "right": (5.2, 0.85)},
]
GOAL = (7.0, 2.85)


def read_windows(folder):
    """pia's `windows.bin` (layout 2, `crates/learn/dataset/src/store.rs`), CRC checked."""
    raw = open(os.path.join(folder, "windows.bin"), "rb").read()
    if zlib.crc32(raw[:-4]) != struct.unpack("<I", raw[-4:])[0]:
        sys.exit("windows.bin: CRC mismatch")
    assert raw[:8] == b"PIAWIN\0\n"
    version, past, future, cells, map_bytes, ns = struct.unpack("<6I", raw[8:32])
    frames, windows = struct.unpack("<2Q", raw[32:48])
    assert (version, past, future, ns) == (2, PAST, HORIZON, NS), (version, past, future, ns)
    o = 48 + frames * map_bytes
    scalars = np.frombuffer(raw, "<f4", frames * ns, o).reshape(frames, ns).astype(np.float64)
    o += frames * ns * 4
    idx = np.frombuffer(raw, np.uint8, windows * 12, o).reshape(windows, 12)
    first = idx[:, 0:4].copy().view("<u4")[:, 0].astype(np.int64)
    run = idx[:, 4:8].copy().view("<u4")[:, 0].astype(np.int64)
    o += windows * 12
    future_force = np.frombuffer(raw, "<f4", windows * future * 2, o).reshape(windows, future, 2).astype(np.float64)
    return scalars, first, run, future_force


def robot_frame(px, py, c, s, x, y):
    dx, dy = x - px, y - py
    return c * dx + s * dy, -s * dx + c * dy


def newest(times, t, skew):
    """Index of the newest message at or before t + skew (None if none)."""
    i = bisect_right(times, t + skew) - 1
    return i if i >= 0 else None


def run_extras(path, stored_poses, skew_ns, dt_ns, max_repair):
    """Each stored frame's grid time, matched by its odometry pose, and its candidates."""
    odom, human, diag = [], [], []
    with open(path, "rb") as f:
        for _, ch, m in make_reader(f).iter_messages(
                topics=["/mobile_base_controller/odom", "/pia/human_pose", "/pia/diagnostics"]):
            if ch.topic == "/pia/human_pose":
                p = TS.deserialize_cdr(m.data, "geometry_msgs/msg/PoseStamped").pose.position
                human.append((m.log_time, p.x, p.y))
            elif ch.topic == "/pia/diagnostics":
                d = json.loads(TS.deserialize_cdr(m.data, "std_msgs/msg/String").data)
                diag.append((m.log_time, d.get("waypoint"), d.get("path") or []))
            else:
                p = TS.deserialize_cdr(m.data, "nav_msgs/msg/Odometry").pose.pose.position
                odom.append((m.log_time, p.x, p.y))
    for series in (odom, human, diag):
        series.sort(key=lambda r: r[0])
    # The route taken: per decision, the option whose via point the base passed nearest,
    # and when; then the via points in the order they were passed.
    xy = np.array([(x, y) for _, x, y in odom])
    passed = []
    for options in DECISIONS:
        best = min(options.items(), key=lambda kv: np.min(np.hypot(xy[:, 0] - kv[1][0], xy[:, 1] - kv[1][1])))
        at = int(np.argmin(np.hypot(xy[:, 0] - best[1][0], xy[:, 1] - best[1][1])))
        passed.append((odom[at][0], best[0], best[1]))
    passed.sort()
    # The grid as pia builds it (`pia_window::match_grid`, `repair_gaps`): frame k at
    # t0 + k·dt holds the newest odometry at or before it + skew, not older than it − skew,
    # held through gaps of at most max_repair frames. Each stored frame is then the next
    # grid frame whose pose it holds.
    t_odom = [t for t, _, _ in odom]
    t0, dt = t_odom[0], dt_ns
    n = (t_odom[-1] - t0 + skew_ns) // dt + 1
    raw = []
    for k in range(n):
        g = t0 + k * dt
        i = newest(t_odom, g, skew_ns)
        raw.append(i if i is not None and t_odom[i] + skew_ns >= g else None)
    k = 0
    while k < n:  # a gap of at most max_repair frames after a message holds that message
        if raw[k] is not None:
            k += 1
            continue
        start = k
        while k < n and raw[k] is None:
            k += 1
        if start > 0 and k - start <= max_repair:
            raw[start:k] = [raw[start - 1]] * (k - start)
    grid = [(t0 + k * dt, m) for k, m in enumerate(raw)]
    t_h, t_d = [t for t, _, _ in human], [t for t, _, _ in diag]
    out, k = [], 0
    for px, py, c, s in stored_poses:
        while k < n and (grid[k][1] is None or np.float32(odom[grid[k][1]][1]) != np.float32(px)
                         or np.float32(odom[grid[k][1]][2]) != np.float32(py)):
            k += 1
        if k == n:
            raise SystemExit(f"{path}: a stored frame's pose is at no grid frame")
        t = grid[k][0]
        h = newest(t_h, t, skew_ns)
        partner = robot_frame(px, py, c, s, human[h][1], human[h][2]) if h is not None else (0.0, 0.0)
        d = newest(t_d, t, skew_ns)
        if d is not None and diag[d][1] is not None:
            wx, wy = diag[d][1]
            route_wp = robot_frame(px, py, c, s, wx, wy)
            pts = [(px, py)] + [tuple(p) for p in diag[d][2]]
            length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:]))
        else:
            route_wp, length = (0.0, 0.0), 0.0
        ahead = [v for (tp, _, v) in passed if tp > t]
        nx, ny = ahead[0] if ahead else GOAL
        oracle = robot_frame(px, py, c, s, nx, ny)
        out.append((partner[0], partner[1], route_wp[0], route_wp[1], length, oracle[0], oracle[1]))
        k += 1  # the next stored frame is a later grid frame
    return np.array(out), [name for _, name, _ in passed]


EXTRA = {"partner": [0, 1], "route": [2, 3, 4], "oracle": [5, 6], "partner+route": [0, 1, 2, 3, 4]}


def features(scal, extra, first, past_force, cols, mean, std, emean, estd):
    """pia's History features (normalised scalars), then each candidate's 20 frames."""
    n = len(first)
    rows = first[:, None] + np.arange(PAST)[None, :]
    last = past_force[:, -1, :]
    rel = past_force - last[:, None, :]
    rel[:, -1, :] = last
    parts = [rel.reshape(n, PAST * 2), ((scal[rows] - mean) / std).reshape(n, PAST * NS)]
    if cols:
        parts.append(((extra[rows][:, :, cols] - emean[cols]) / estd[cols]).reshape(n, PAST * len(cols)))
    parts.append(np.ones((n, 1)))
    return np.concatenate(parts, axis=1)


def per_volunteer(err, win, run_of, vol_of):
    """A run's windows averaged, a volunteer's runs averaged: {volunteer: (HORIZON,)}."""
    by_run = defaultdict(list)
    for e, w in zip(err, win):
        by_run[run_of[w]].append(e)
    by_vol = defaultdict(list)
    for r, es in by_run.items():
        by_vol[vol_of[r]].append(np.mean(es, axis=0))
    return {v: np.mean(rs, axis=0) for v, rs in by_vol.items()}


def fit_mlp(X, Y, tr, va, run, vol_of, seed, hidden=120, epochs=25, lr=1e-3, batch=64, wd=1e-4):
    """A one-hidden-layer ReLU network (as pia's `fit_mlp`: 120 units, AdamW), standardised
    inputs, the residual target, the epoch kept by the validation volunteers' 1 s MAE
    (epoch 0: all-zero output, persistence)."""
    rng = np.random.default_rng(seed)
    X = X.astype(np.float32)
    Y = Y.astype(np.float32)
    mu, sd = X[tr].mean(0), X[tr].std(0)
    sd[sd < 1e-6] = 1.0
    Xs = (X - mu) / sd
    ys = max(float(np.abs(Y[tr]).mean()), 1e-6)
    d = X.shape[1]
    P = {"w1": rng.normal(0, math.sqrt(2 / d), (d, hidden)).astype(np.float32), "b1": np.zeros(hidden, np.float32),
         "w2": np.zeros((hidden, Y.shape[1]), np.float32), "b2": np.zeros(Y.shape[1], np.float32)}
    M = {k: np.zeros_like(v) for k, v in P.items()}
    V = {k: np.zeros_like(v) for k, v in P.items()}

    def predict(idx):
        h = np.maximum(Xs[idx] @ P["w1"] + P["b1"], 0)
        return (h @ P["w2"] + P["b2"]) * ys

    def val_figure():
        err = np.hypot(*(predict(va) - Y[va]).reshape(-1, HORIZON, 2).transpose(2, 0, 1))
        return np.mean([e[-1] for e in per_volunteer(err, va, run, vol_of).values()])

    best = (val_figure(), {k: v.copy() for k, v in P.items()}, 0)
    step = 0
    for epoch in range(1, epochs + 1):
        order = rng.permutation(tr)
        for b in range(0, len(order), batch):
            idx = order[b:b + batch]
            x = Xs[idx]
            z = x @ P["w1"] + P["b1"]
            h = np.maximum(z, 0)
            out = h @ P["w2"] + P["b2"]
            g = (out - Y[idx] / ys) * (2 / len(idx) / Y.shape[1])
            G = {"w2": h.T @ g, "b2": g.sum(0)}
            gh = (g @ P["w2"].T) * (z > 0)
            G["w1"], G["b1"] = x.T @ gh, gh.sum(0)
            step += 1
            for k in P:
                M[k] = 0.9 * M[k] + 0.1 * G[k]
                V[k] = 0.999 * V[k] + 0.001 * G[k] ** 2
                mh, vh = M[k] / (1 - 0.9 ** step), V[k] / (1 - 0.999 ** step)
                P[k] -= lr * (mh / (np.sqrt(vh) + 1e-8) + (wd * P[k] if k.startswith("w") else 0))
        f = val_figure()
        if f < best[0]:
            best = (f, {k: v.copy() for k, v in P.items()}, epoch)
    P.update(best[1])
    return predict, best[2]


def main(windows_dir, runs_dir, cv_path, with_mlp=False):
    manifest = json.load(open(os.path.join(windows_dir, "manifest.json")))
    cfg = manifest["config"]
    skew_ns = int(round(cfg["max_skew_s"] * 1e9))
    scal, first, run, future = read_windows(windows_dir)
    n_win = len(first)
    runs = manifest["runs"]
    vol_of = [r["volunteer"] for r in runs]
    # Past forces (raw) are the stored frames' human force; each run's stored frames, in order.
    past_force = scal[first[:, None] + np.arange(PAST)[None, :]][:, :, 0:2]
    extra = np.zeros((len(scal), 7))
    routes = {}
    for r, info in enumerate(runs):
        frames = sorted({int(f) + k for f in first[run == r] for k in range(PAST)})
        poses = scal[frames][:, POSE]
        path = os.path.join(runs_dir, os.path.basename(info["file"]))
        ex, taken = run_extras(path, poses, skew_ns, int(round(cfg["dt_s"] * 1e9)), cfg["max_repair_frames"])
        extra[frames] = ex
        routes[os.path.basename(info["file"])] = taken
    plan = json.load(open(cv_path))
    ref = {p["volunteer"]: p["mae_n"]["linear"] for p in plan["per_volunteer"]}
    target = (future - past_force[:, -1:, :]).reshape(n_win, HORIZON * 2)
    variants = ["ridge"] + list(EXTRA)
    mlp_variants = ["mlp", "mlp+partner", "mlp+route", "mlp+oracle", "mlp+partner+route"] if with_mlp else []
    variants += mlp_variants
    scores = {v: defaultdict(list) for v in variants}  # volunteer -> [rotation's (HORIZON,)]
    fold_of = {}
    chosen = defaultdict(list)
    for fold in plan["plan"]:
        test = set(fold["test"])
        for v in test:
            fold_of[v] = fold["fold"]
        for val in fold["val"]:
            val = set(val)
            split = np.array(["test" if vol_of[r] in test else "val" if vol_of[r] in val else "train" for r in run])
            tr, va, te = (np.where(split == s)[0] for s in ("train", "val", "test"))
            used = np.unique((first[tr][:, None] + np.arange(PAST)[None, :]).ravel())
            mean, std = scal[used].mean(0), scal[used].std(0)
            std = np.where(std >= MIN_STD, std, 1.0)
            emean, estd = extra[used].mean(0), extra[used].std(0)
            estd = np.where(estd >= MIN_STD, estd, 1.0)
            for name in variants:
                cols = EXTRA.get(name.removeprefix("mlp+"), []) if name != "mlp" else []
                X = features(scal, extra, first, past_force, cols, mean, std, emean, estd)
                if name.startswith("mlp"):
                    predict, epoch = fit_mlp(X, target, tr, va, run, vol_of, seed=len(chosen[name]))
                    chosen[name].append(epoch)
                    err = np.hypot(*(predict(te) - target[te]).reshape(-1, HORIZON, 2).transpose(2, 0, 1))
                    for v, e in per_volunteer(err, te, run, vol_of).items():
                        scores[name][v].append(e)
                    print(f"fold {fold['fold']} {name}: kept epoch {epoch}", file=sys.stderr, flush=True)
                    continue
                xtx, xty, n = X[tr].T @ X[tr], X[tr].T @ target[tr], len(tr)
                best = None
                for lam in GRID:
                    w = np.linalg.solve(xtx + np.eye(len(xtx)) * max(lam * n, 1e-12), xty)
                    pred = (X[va] @ w).reshape(-1, HORIZON, 2)
                    err = np.hypot(*(pred - target[va].reshape(-1, HORIZON, 2)).transpose(2, 0, 1))
                    fig = np.mean([e[-1] for e in per_volunteer(err, va, run, vol_of).values()])
                    if best is None or fig < best[0]:
                        best = (fig, lam, w)
                chosen[name].append(best[1])
                pred = (X[te] @ best[2]).reshape(-1, HORIZON, 2)
                err = np.hypot(*(pred - target[te].reshape(-1, HORIZON, 2)).transpose(2, 0, 1))
                for v, e in per_volunteer(err, te, run, vol_of).items():
                    scores[name][v].append(e)
    vols = sorted(scores["ridge"])
    mae = {name: {v: np.mean(scores[name][v], axis=0) for v in vols} for name in variants}
    rng = np.random.default_rng(0)
    boot = rng.integers(0, len(vols), size=(10000, len(vols)))
    rows = []
    compared = [(name, "ridge") for name in EXTRA] + [(name, "ridge") for name in mlp_variants]
    compared += [(name, "mlp") for name in mlp_variants[1:]]
    for name, base in compared:
        cols = EXTRA.get(name.removeprefix("mlp+"), []) if name != "mlp" else []
        row = {"inputs": name, "base": base, "columns_per_frame": len(cols), "skill": [], "ci95": [],
               "volunteers_better": [], "folds_won": [],
               ("kept_epochs" if name.startswith("mlp") else "ridge_lambda"): sorted(set(chosen[name]))}
        for k in range(HORIZON):
            lr = np.array([math.log(mae[name][v][k] / mae[base][v][k]) for v in vols])
            row["skill"].append(1 - math.exp(lr.mean()))
            b = 1 - np.exp(lr[boot].mean(axis=1))
            row["ci95"].append([float(np.quantile(b, 0.025)), float(np.quantile(b, 0.975))])
            row["volunteers_better"].append(int((lr < 0).sum()))
            by_fold = defaultdict(list)
            for v, x in zip(vols, lr):
                by_fold[fold_of[v]].append(x)
            row["folds_won"].append(int(sum(np.mean(x) < 0 for x in by_fold.values())))
        rows.append(row)
    # The replication: the plain ridge against pia cv's `linear`, volunteer by volunteer.
    rel = {k: [mae["ridge"][v][k] / ref[v][k] - 1 for v in vols] for k in (0, 4, 9)}
    result = {
        "what": __doc__.split("\n\n")[0],
        "command": "target/ci-python/bin/python docs/figures/predictor-inputs/inputs.py" + (" --mlp" if with_mlp else "") + " WINDOWS_DIR RUNS_DIR "
                   "docs/figures/predictor-select/cv.json > docs/figures/predictor-inputs/inputs.json",
        "machine": "this project's 2-core machine (numpy %s, Python mcap, rosbags 0.11.9)" % np.__version__,
        "date": "2026-12-25",
        "windows": {"dir": windows_dir, "windows": int(n_win), "runs": len(runs), "volunteers": len(vols)},
        "replication": {"what": "the plain ridge's per-volunteer MAE here against cv.json's linear, relative",
                        **{f"step_{k + 1}": {"mean": float(np.mean(x)), "max_abs": float(np.max(np.abs(x)))}
                           for k, x in rel.items()}},
        "ridge_mae_n_at_1s": float(np.mean([mae["ridge"][v][9] for v in vols])),
        "rows": rows,
        "routes_taken": {"-".join(r): sum(1 for x in routes.values() if tuple(x) == r)
                         for r in sorted({tuple(x) for x in routes.values()})},
    }
    json.dump(result, sys.stdout, indent=1)
    print()


LABELS = [("partner", "the partner's position (2 a frame)"),
          ("route", "the robot's plan: its waypoint and the plan's length (3)"),
          ("partner+route", "both (5)"),
          ("oracle", "**oracle**: the next via point of the route taken (2)")]


def table(path):
    """The markdown table of a result file: each input's worth at 1 s to each forecaster."""
    rows = {(r["inputs"], r["base"]): r for r in json.load(open(path))["rows"]}

    def cell(name, base, k=9):
        r = rows[(name, base)]
        m = lambda x: f"{100 * x:+.1f}".replace("-", "\u2212")
        ci = r["ci95"][k]
        return f"{m(r['skill'][k])} % [{m(ci[0])}, {m(ci[1])}], {r['volunteers_better'][k]}/24, {r['folds_won'][k]}/6"

    out = ["| inputs added to the window's (at 1 s, 24 held-out volunteers) | the ridge: vs the plain ridge [95 %], "
           "volunteers better, folds won | the MLP: vs the plain MLP | the MLP: vs the plain ridge |",
           "|---|---|---|---|",
           f"| none | \u2014 | \u2014 | {cell('mlp', 'ridge')} |"]
    for name, label in LABELS:
        out.append(f"| {label} | {cell(name, 'ridge')} | {cell('mlp+' + name, 'mlp')} | {cell('mlp+' + name, 'ridge')} |")
    print("\n".join(out))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--table"] and len(sys.argv) == 3:
        table(sys.argv[2])
        sys.exit(0)
    if np is None:
        sys.exit("inputs.py needs numpy, mcap and rosbags (target/ci-python has them)")
    args = [a for a in sys.argv[1:] if a != "--mlp"]
    if len(args) != 3:
        sys.exit(__doc__)
    main(*args, with_mlp="--mlp" in sys.argv[1:])
