"""The same CNN-LSTM in PyTorch eager, timed as `cargo bench -p pia-model --bench inference` times
pia's Burn model, so the two can be compared side by side on one machine.

Architecture (pia's `CnnLstmConfig` defaults): three stride-2 convolutions 1→8 (5×5, padding 2),
8→16 (3×3, padding 1), 16→32 (3×3, padding 1), ReLU after each, global average pooling per
100 × 100 frame; the 32 features joined with 8 scalars; an LSTM of 64 over 20 steps; a linear
head to 10 × 2. Inputs as in the Rust bench: binary grids with every 37th cell occupied.

    python3 model/benches/reference_cnn_lstm.py        # needs torch (pip install torch)

Prints one JSON object: median milliseconds per call for each case.
"""

import json
import statistics
import time

import torch
from torch import nn

CELLS, PAST, SCALARS, HIDDEN, HORIZON = 100, 20, 8, 64, 10


class CnnLstm(nn.Module):
    def __init__(self):
        super().__init__()
        self.conv1 = nn.Conv2d(1, 8, 5, stride=2, padding=2)
        self.conv2 = nn.Conv2d(8, 16, 3, stride=2, padding=1)
        self.conv3 = nn.Conv2d(16, 32, 3, stride=2, padding=1)
        self.lstm = nn.LSTM(32 + SCALARS, HIDDEN, batch_first=True)
        self.head = nn.Linear(HIDDEN, HORIZON * 2)

    def encode(self, maps):  # [N, 1, H, W] -> [N, 32]
        x = torch.relu(self.conv1(maps))
        x = torch.relu(self.conv2(x))
        x = torch.relu(self.conv3(x))
        return x.mean(dim=(2, 3))

    def forward_features(self, feats):  # [B, T, 40]
        _, (h, _) = self.lstm(feats)
        return self.head(h[-1]).reshape(-1, HORIZON, 2)

    def forward(self, maps, scalars):  # [B, T, H, W], [B, T, S]
        b, t, hh, ww = maps.shape
        enc = self.encode(maps.reshape(b * t, 1, hh, ww)).reshape(b, t, -1)
        return self.forward_features(torch.cat([enc, scalars], dim=2))


def grids(n):
    flat = torch.zeros(n * CELLS * CELLS)
    flat[::37] = 1.0
    return flat


def timed(fn, seconds=3.0, warmup=5):
    for _ in range(warmup):
        fn()
    samples = []
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or len(samples) < 10:
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(samples)


def main():
    torch.manual_seed(0)
    model = CnnLstm().eval()
    params = sum(p.numel() for p in model.parameters())
    out = {"torch": torch.__version__, "parameters": params}
    with torch.inference_mode():
        for threads in (1, 2):
            torch.set_num_threads(threads)
            for batch in (1, 32):
                maps = grids(batch * PAST).reshape(batch, PAST, CELLS, CELLS)
                scal = torch.arange(batch * PAST * SCALARS, dtype=torch.float32).reshape(batch, PAST, SCALARS) % 5 * 0.1
                out[f"full_window_{threads}t_b{batch}_ms"] = timed(lambda: model(maps, scal))
            frame = grids(1).reshape(1, 1, CELLS, CELLS)
            feats = torch.arange(PAST * (32 + SCALARS), dtype=torch.float32).reshape(1, PAST, 32 + SCALARS) % 7 * 0.1
            out[f"serving_tick_{threads}t_ms"] = timed(lambda: (model.encode(frame), model.forward_features(feats)))
            out[f"lstm_head_{threads}t_ms"] = timed(lambda: model.forward_features(feats))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
