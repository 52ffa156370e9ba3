"""The same CNN-LSTM in PyTorch eager, built from a pia `model_config.json`, timed as pia
times its Burn model, so the two can be compared side by side on one machine.

Architecture (pia's `CnnLstmConfig`): one stride-2 convolution per `channels` entry with
its `kernels` size (padding k // 2), ReLU after each, global average pooling per
`map_cells` × `map_cells` frame; the last channel count joined with `scalar_features`
scalars; an LSTM of `hidden` over `past` steps; a linear head to `horizon` × 2 outputs
(× 4 with `predict_velocity`). Without `--config`, pia's defaults.

    python3 crates/learn/model/benches/reference_cnn_lstm.py                       # inference, as `cargo bench -p pia-model --bench inference`
    python3 crates/learn/model/benches/reference_cnn_lstm.py --mode train --config trained-model/model_config.json
                                                                      # training, to compare with training.json's windows_per_s

Inference: binary grids with every 37th cell occupied, median milliseconds per call.
Training: forward, MSE loss, backward and one Adam step (lr 5e-4) per batch, each batch
gathered from a pool of 512 stored windows in a fresh random order (pia's figure includes
its batch assembly too); windows per second over at least `--seconds`. Threads:
`--threads` (default 2, as `RAYON_NUM_THREADS=2` for pia). Prints one JSON object.
"""

import argparse
import json
import statistics
import time

import torch
from torch import nn

DEFAULTS = {
    "map_cells": 100,
    "scalar_features": 12,
    "past": 20,
    "horizon": 10,
    "channels": [8, 16, 32],
    "kernels": [5, 3, 3],
    "hidden": 64,
    "predict_velocity": False,
}


class CnnLstm(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        chans = [1] + list(cfg["channels"])
        self.convs = nn.ModuleList(
            nn.Conv2d(cin, cout, k, stride=2, padding=k // 2) for cin, cout, k in zip(chans, chans[1:], cfg["kernels"])
        )
        self.outputs = 4 if cfg["predict_velocity"] else 2
        self.horizon = cfg["horizon"]
        self.lstm = nn.LSTM(chans[-1] + cfg["scalar_features"], cfg["hidden"], batch_first=True)
        self.head = nn.Linear(cfg["hidden"], cfg["horizon"] * self.outputs)

    def encode(self, maps):  # [N, 1, H, W] -> [N, C]
        x = maps
        for conv in self.convs:
            x = torch.relu(conv(x))
        return x.mean(dim=(2, 3))

    def forward_features(self, feats):  # [B, T, C + S]
        _, (h, _) = self.lstm(feats)
        return self.head(h[-1]).reshape(-1, self.horizon, self.outputs)

    def forward(self, maps, scalars):  # [B, T, H, W], [B, T, S]
        b, t, hh, ww = maps.shape
        enc = self.encode(maps.reshape(b * t, 1, hh, ww)).reshape(b, t, -1)
        return self.forward_features(torch.cat([enc, scalars], dim=2))


def grids(n, cells):
    flat = torch.zeros(n * cells * cells)
    flat[::37] = 1.0
    return flat


def timed(fn, seconds, warmup=5):
    for _ in range(warmup):
        fn()
    samples = []
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or len(samples) < 10:
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(samples)


def inference(model, cfg, seconds, out):
    cells, past, scalars = cfg["map_cells"], cfg["past"], cfg["scalar_features"]
    feat = model.convs[-1].out_channels + scalars
    with torch.inference_mode():
        for batch in (1, 32):
            maps = grids(batch * past, cells).reshape(batch, past, cells, cells)
            scal = torch.arange(batch * past * scalars, dtype=torch.float32).reshape(batch, past, scalars) % 5 * 0.1
            out[f"full_window_b{batch}_ms"] = timed(lambda: model(maps, scal), seconds)
        frame = grids(1, cells).reshape(1, 1, cells, cells)
        feats = torch.arange(past * feat, dtype=torch.float32).reshape(1, past, feat) % 7 * 0.1
        out["serving_tick_ms"] = timed(lambda: (model.encode(frame), model.forward_features(feats)), seconds)
        out["lstm_head_ms"] = timed(lambda: model.forward_features(feats), seconds)


def train(model, cfg, batch, seconds, out):
    cells, past, scalars = cfg["map_cells"], cfg["past"], cfg["scalar_features"]
    gen = torch.Generator().manual_seed(1)
    pool = 512
    # Sparse binary grids like a LiDAR's occupancy (about 3 % of the cells), scalars, targets.
    maps = (torch.rand(pool, past, cells, cells, generator=gen) < 0.03).float()
    scal = torch.randn(pool, past, scalars, generator=gen)
    target = torch.randn(pool, model.horizon, model.outputs, generator=gen)
    opt = torch.optim.Adam(model.parameters(), lr=5e-4)
    loss_fn = nn.MSELoss()
    model.train()

    def epoch_steps():
        order = torch.randperm(pool, generator=gen)
        for i in range(0, pool - batch + 1, batch):
            idx = order[i : i + batch]
            yield maps.index_select(0, idx), scal.index_select(0, idx), target.index_select(0, idx)

    def step(m, s, y):
        opt.zero_grad(set_to_none=True)
        loss = loss_fn(model(m, s), y)
        loss.backward()
        opt.step()
        return loss.item()

    for m, s, y in list(epoch_steps())[:3]:  # warm-up
        step(m, s, y)
    windows, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or windows < 10 * batch:
        for m, s, y in epoch_steps():
            step(m, s, y)
            windows += batch
    elapsed = time.perf_counter() - start
    out["train_batch"] = batch
    out["train_windows"] = windows
    out["train_windows_per_s"] = windows / elapsed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", help="a pia model_config.json (default: pia's defaults)")
    ap.add_argument("--mode", choices=["inference", "train"], default="inference")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    cfg = dict(DEFAULTS)
    if args.config:
        with open(args.config) as f:
            cfg.update(json.load(f))
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    model = CnnLstm(cfg)
    out = {
        "torch": torch.__version__,
        "threads": args.threads,
        "config": cfg,
        "parameters": sum(p.numel() for p in model.parameters()),
    }
    if args.mode == "train":
        train(model, cfg, args.batch, args.seconds, out)
    else:
        model.eval()
        inference(model, cfg, args.seconds, out)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
