"""Train the beat network (issue 21) on the set ``scripts/make_beat_data.py`` wrote; resumable.

Run (the ``train`` extra, PyTorch's CPU build: ``pip install -e '.[train]'``):

    nohup nice -n 19 python scripts/train_beat_model.py --data /work/beatdata/set \
        --checkpoints /work/beatdata/checkpoints --log /work/beatdata/train.log &

Every ``--every`` minutes it writes ``CHECKPOINTS/last.npz`` (weights, Adam's moments, the step, both random
generators' states: a restart continues the same run) and, when the validation loss improved, ``best.npz``;
restarted with the same arguments it resumes from ``last.npz``. Checkpoints are ``.npz`` without pickle,
like everything the project saves. Export the weights for :mod:`gpchoreo.music.beat_net` with

    python scripts/train_beat_model.py --checkpoints /work/beatdata/checkpoints --export weights.npz

The model here and :func:`gpchoreo.music.beat_net.forward` are the same network (``tests/test_beat_net.py``
checks it to 1e-5 on random weights).

Training: random 20 s crops, time-stretched by 0.8-1.25 (the labels with them), weighted binary cross-entropy
on beat and downbeat targets widened to the neighbouring frames (half weight), Adam with a cosine learning rate.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from gpchoreo.music.beat_net import (FPS, TEMPO_RANGE, TEMPO_WINDOW, NetConfig, parameter_shapes,  # noqa: E402
                                     tempo_bpms)


class BeatTCN(nn.Module):
    """The TCN of :mod:`gpchoreo.music.beat_net` in PyTorch (same parameter names and shapes)."""

    def __init__(self, cfg: NetConfig, dropout: float = 0.1):
        super().__init__()
        self.cfg = cfg
        c = cfg.channels
        self.stem = nn.Conv1d(cfg.n_in, c, cfg.stem_kernel, padding=cfg.stem_kernel // 2)
        self.blocks = nn.ModuleList()
        for d in cfg.dilations:
            blk = nn.Module()
            blk.dil = nn.Conv1d(c, c, cfg.kernel, dilation=d, padding=d * (cfg.kernel - 1) // 2)
            blk.mix = nn.Conv1d(c, c, 1)
            nn.init.normal_(blk.mix.weight, std=0.1 / np.sqrt(c))  # small residual steps at the start
            self.blocks.append(blk)
        self.head = nn.Conv1d(c, 2, 1)
        if cfg.tempo_bins:
            self.tempo = nn.Linear(c, cfg.tempo_bins)
        self.drop = nn.Dropout(dropout)
        self.act = nn.ELU()

    def forward(self, x, mask=None):
        """x (batch, T, n_in) -> logits (batch, T, 2); with ``mask`` (batch, T) and a tempo head, also the
        tempo logits (batch, tempo_bins) from the mean of the head's input over each crop's valid frames."""
        h = self.stem(x.transpose(1, 2))
        for blk in self.blocks:
            z = self.drop(self.act(blk.dil(self.act(h))))
            h = h + blk.mix(z)
        top = self.act(h)
        logits = self.head(top).transpose(1, 2)
        if mask is None or not self.cfg.tempo_bins:
            return logits
        pooled = (top * mask[:, None, :]).sum(-1) / mask.sum(-1, keepdim=True).clamp(min=1)
        return logits, self.tempo(pooled)


# ------------------------------------------------------------------------------------------ data
class Pieces:
    """The rendered set in memory: per piece its features (float16) and its beat times and numbers."""

    def __init__(self, folders):
        self.feats, self.beats, self.nums, self.val = [], [], [], []
        folders = [Path(f) for f in ([folders] if isinstance(folders, (str, Path)) else folders)]
        for shard in [s for f in folders for s in sorted(f.glob("shard_*.npz"))]:
            with np.load(shard, allow_pickle=False) as z:
                f, fo, bo = z["feats"], z["frame_offsets"], z["beat_offsets"]
                for i in range(len(fo) - 1):
                    self.feats.append(f[fo[i]:fo[i + 1]])
                    self.beats.append(z["beat_times"][bo[i]:bo[i + 1]])
                    self.nums.append(z["beat_numbers"][bo[i]:bo[i + 1]])
                    self.val.append(bool(z["is_val"][i]))
        if not self.feats:
            raise SystemExit(f"no shard_*.npz in {', '.join(map(str, folders))}")
        self.train_ids = [i for i, v in enumerate(self.val) if not v]
        self.val_ids = [i for i, v in enumerate(self.val) if v]

    def stats(self):
        x = np.concatenate([self.feats[i] for i in self.train_ids]).astype(np.float64)
        return x.mean(axis=0).astype(np.float32), (x.std(axis=0) + 1e-3).astype(np.float32)

    def frames(self, ids):
        return sum(self.feats[i].shape[0] for i in ids)


def targets(times, nums, n, t0=0.0, scale=1.0):
    """Widened beat and downbeat targets (n, 2) for beats at ``(times - t0) / scale`` seconds."""
    y = np.zeros((n, 2), dtype=np.float32)
    for col, sel in ((0, np.ones(times.size, bool)), (1, nums == 1)):
        f = np.rint((times[sel] - t0) / scale * FPS).astype(np.int64)
        for off, w in ((-1, 0.5), (1, 0.5), (0, 1.0)):
            g = f + off
            g = g[(g >= 0) & (g < n)]
            y[g, col] = np.maximum(y[g, col], w)
    return y


TEMPO_SIGMA = 0.02  # width (natural-log units: 2 %) of the tempo target around a crop's tempo


def tempo_target(times, n, t0, scale, n_bins):
    """The tempo head's target for a crop: a normalised Gaussian over :func:`tempo_bpms` in log tempo around
    60 / (median beat interval of the crop's beats), shape (n_bins,); zeros with fewer than 4 beats in it."""
    t = (times - t0) / scale
    t = t[(t >= 0) & (t < n / FPS)]
    out = np.zeros(n_bins, np.float32)
    if t.size < 4 or n_bins == 0:
        return out
    bpm = 60.0 / float(np.median(np.diff(t)))
    if not TEMPO_RANGE[0] <= bpm <= TEMPO_RANGE[1]:
        return out
    g = np.exp(-0.5 * ((np.log(tempo_bpms(n_bins)) - np.log(bpm)) / TEMPO_SIGMA) ** 2)
    return (g / g.sum()).astype(np.float32)


def batch(data: Pieces, rng, size: int, length: int, mean, std, aug: bool = False, tempo_bins: int = 0):
    """``size`` random crops of ``length`` frames, time-stretched; features, targets and a mask.

    With ``aug``, each crop also gets a random level (+-12 dB) and half of them a band of 2-15 mel bands set
    to the training mean. With ``tempo_bins``, also each crop's tempo target (:func:`tempo_target`)."""
    ids = np.array(data.train_ids)
    w = np.array([data.feats[i].shape[0] for i in ids], dtype=np.float64)
    x = np.zeros((size, length, mean.size), np.float32)
    y = np.zeros((size, length, 2), np.float32)
    m = np.zeros((size, length), np.float32)
    tt = np.zeros((size, tempo_bins), np.float32)
    for b in range(size):
        i = int(rng.choice(ids, p=w / w.sum()))
        f = data.feats[i]
        s = float(np.exp(rng.uniform(np.log(0.8), np.log(1.25))))  # source frames per output frame
        span = length * s
        a = float(rng.uniform(0, max(0.0, f.shape[0] - span)))
        src = a + np.arange(length) * s
        n = int(np.sum(src < f.shape[0] - 1))
        lo = np.floor(src[:n]).astype(np.int64)
        frac = (src[:n] - lo)[:, None]
        seg = f[lo].astype(np.float32) * (1 - frac) + f[lo + 1].astype(np.float32) * frac
        if aug:
            # a level change: log1p(g * (e^x - 1)) is exactly the feature of the audio scaled in magnitude by g
            g = float(10 ** (rng.uniform(-12, 12) / 20))
            seg = np.log1p(g * np.expm1(seg))
        x[b, :n] = (seg - mean) / std
        if aug and rng.random() < 0.5:  # a band of the spectrum lost (as by a filter or a missing instrument)
            w0 = int(rng.integers(2, 16))
            f0 = int(rng.integers(0, mean.size - w0))
            x[b, :n, f0:f0 + w0] = 0.0
        y[b] = targets(data.beats[i], data.nums[i], length, t0=a / FPS, scale=s)
        y[b, n:] = 0
        m[b, :n] = 1
        tt[b] = tempo_target(data.beats[i], n, a / FPS, s, tempo_bins)
    return torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(m), torch.from_numpy(tt)


POS_WEIGHT = torch.tensor([4.0, 8.0])  # beats are ~1 frame in 25, downbeats ~1 in 100


def loss_fn(logits, y, m):
    l = nn.functional.binary_cross_entropy_with_logits(logits, y, pos_weight=POS_WEIGHT, reduction="none")
    return (l.sum(-1) * m).sum() / m.sum().clamp(min=1)


def tempo_loss(tlogits, tt):
    """Cross-entropy of the tempo head against the soft targets, over the crops that have one."""
    has = tt.sum(-1) > 0
    if not bool(has.any()):
        return tlogits.sum() * 0.0
    return -(tt[has] * torch.log_softmax(tlogits[has], -1)).sum(-1).mean()


# ------------------------------------------------------------------------------------------ evaluation
def f_measure(ref, est, tol=0.07):
    """Beat F-measure with a +-tol s window, each reference matched once, greedily: close to mir_eval's (which
    matches optimally and scores two empty lists 0, where this scores them 1); only for the training log."""
    if ref.size == 0 or est.size == 0:
        return float(ref.size == est.size)
    used = np.zeros(est.size, bool)
    hit = 0
    for r in ref:
        j = np.flatnonzero((np.abs(est - r) <= tol) & ~used)
        if j.size:
            used[j[np.argmin(np.abs(est[j] - r))]] = True
            hit += 1
    p, q = hit / est.size, hit / ref.size
    return 0.0 if hit == 0 else 2 * p * q / (p + q)


def peaks(act, thr=0.4):
    """Frames that are local maxima above thr, at least 0.2 s apart, as seconds (a crude read-out for the log)."""
    cand = np.flatnonzero((act[1:-1] >= act[:-2]) & (act[1:-1] > act[2:]) & (act[1:-1] > thr)) + 1
    out = []
    for c in cand:
        if not out or c - out[-1] >= 0.2 * FPS:
            out.append(c)
        elif act[c] > act[out[-1]]:
            out[-1] = c
    return np.array(out) / FPS


@torch.no_grad()
def validate(model, data: Pieces, mean, std):
    model.eval()
    losses, fb, fd, tempo_hits = [], [], [], []
    for i in data.val_ids:
        f = (data.feats[i].astype(np.float32) - mean) / std
        y = targets(data.beats[i], data.nums[i], f.shape[0])
        z = model(torch.from_numpy(f)[None])
        losses.append(float(loss_fn(z, torch.from_numpy(y)[None], torch.ones(1, f.shape[0]))))
        if model.cfg.tempo_bins:  # the tempo of the piece's first window, within 4 %
            n = min(f.shape[0], TEMPO_WINDOW)
            _, tz = model(torch.from_numpy(f[:n])[None], torch.ones(1, n))
            tt = tempo_target(data.beats[i], n, 0.0, 1.0, model.cfg.tempo_bins)
            if tt.sum() > 0:
                bins = tempo_bpms(model.cfg.tempo_bins)
                tempo_hits.append(abs(np.log(bins[int(tz[0].argmax())] / bins[int(tt.argmax())])) < 0.04)
        act = torch.sigmoid(z[0]).numpy()
        fb.append(f_measure(data.beats[i], peaks(act[:, 0])))
        fd.append(f_measure(data.beats[i][data.nums[i] == 1], peaks(act[:, 1])))
    model.train()
    tempo_accuracy = float(np.mean(tempo_hits)) if tempo_hits else float("nan")
    return float(np.mean(losses)), float(np.mean(fb)), float(np.mean(fd)), tempo_accuracy


# ------------------------------------------------------------------------------------------ checkpoints
def save_checkpoint(path: Path, model, opt, step, rng, mean, std, cfg, best, extra=None):
    arrays = {f"param/{k}": v.detach().numpy() for k, v in model.state_dict().items()}
    for gi, group in enumerate(opt.param_groups):
        for pi, p in enumerate(group["params"]):
            st = opt.state.get(p)
            if st:
                arrays[f"adam/{pi}/exp_avg"] = st["exp_avg"].numpy()
                arrays[f"adam/{pi}/exp_avg_sq"] = st["exp_avg_sq"].numpy()
                arrays[f"adam/{pi}/step"] = np.asarray(float(st["step"]))
    arrays["torch_rng"] = torch.get_rng_state().numpy()
    meta = {"step": step, "numpy_rng": rng.bit_generator.state, "best": best, "config": json.loads(cfg.to_json()),
            **(extra or {})}
    arrays["meta"] = np.asarray(json.dumps(meta))
    arrays["feature_mean"], arrays["feature_std"] = mean, std
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load_checkpoint(path: Path, model, opt, rng):
    with np.load(path, allow_pickle=False) as z:
        a = {k: z[k] for k in z.files}
    meta = json.loads(str(a["meta"]))
    model.load_state_dict({k[6:]: torch.from_numpy(v) for k, v in a.items() if k.startswith("param/")})
    params = opt.param_groups[0]["params"]
    for pi, p in enumerate(params):
        if f"adam/{pi}/exp_avg" in a:
            opt.state[p] = {"step": torch.tensor(float(a[f"adam/{pi}/step"])),
                            "exp_avg": torch.from_numpy(a[f"adam/{pi}/exp_avg"]).clone(),
                            "exp_avg_sq": torch.from_numpy(a[f"adam/{pi}/exp_avg_sq"]).clone()}
    torch.set_rng_state(torch.from_numpy(a["torch_rng"]))
    rng.bit_generator.state = meta["numpy_rng"]
    return meta, a["feature_mean"], a["feature_std"]


def export(ckpt: Path, out: Path):
    """Weights for gpchoreo.music.beat_net: one array per parameter, the config, the feature statistics."""
    with np.load(ckpt, allow_pickle=False) as z:
        a = {k: z[k] for k in z.files}
    meta = json.loads(str(a["meta"]))
    cfg = NetConfig(**meta["config"])
    arrays = {k: a[f"param/{k}"].astype(np.float32) for k in parameter_shapes(cfg)}
    arrays.update(config=np.asarray(cfg.to_json()), feature_mean=a["feature_mean"], feature_std=a["feature_std"],
                  trained=np.asarray(json.dumps({"step": meta["step"], "best": meta["best"]})))
    tmp = out.with_name(out.stem + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, out)
    print(f"exported step {meta['step']} ({sum(v.size for k, v in arrays.items() if '.' in k)} parameters) "
          f"to {out} ({out.stat().st_size / 1e6:.2f} MB)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, nargs="+", default=[Path("/work/beatdata/set")],
                    help="one or more folders of shards (a set rendered later with another seed adds to it)")
    ap.add_argument("--checkpoints", type=Path, default=Path("/work/beatdata/checkpoints"))
    ap.add_argument("--log", type=Path, default=Path("/work/beatdata/train.log"))
    ap.add_argument("--steps", type=int, default=12000, help="length of the learning-rate schedule")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--frames", type=int, default=2000, help="crop length, frames (20 s)")
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--every", type=float, default=5.0, help="minutes between checkpoints")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--channels", type=int, default=NetConfig.channels, help="a new run's block width")
    ap.add_argument("--blocks", type=int, default=len(NetConfig.dilations),
                    help="a new run's residual blocks (dilations 1, 2, 4, ...)")
    ap.add_argument("--dropout", type=float, default=0.1)
    ap.add_argument("--augment", action="store_true", help="random level and a masked band per crop")
    ap.add_argument("--tempo-bins", type=int, default=0, help="a new run's tempo head (0: none; e.g. 160)")
    ap.add_argument("--tempo-weight", type=float, default=0.2, help="weight of the tempo head's cross-entropy")
    ap.add_argument("--init", type=Path, help="a new run starts from this checkpoint's weights where names and "
                                              "shapes match (e.g. a run without a tempo head)")
    ap.add_argument("--export", type=Path, help="write the weights of --from to this .npz and stop")
    ap.add_argument("--from", dest="source", default="best", choices=["best", "last"])
    a = ap.parse_args(argv)
    if a.export:
        return export(a.checkpoints / f"{a.source}.npz", a.export)

    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    a.checkpoints.mkdir(parents=True, exist_ok=True)
    log = open(a.log, "a", buffering=1)

    def say(msg):
        log.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {msg}\n")

    data = Pieces(a.data)
    last = a.checkpoints / "last.npz"
    cfg = NetConfig(channels=a.channels, dilations=tuple(2 ** k for k in range(a.blocks)),
                    tempo_bins=a.tempo_bins)
    if last.exists():  # a resumed run keeps the network it started with
        with np.load(last, allow_pickle=False) as z:
            cfg = NetConfig(**json.loads(str(z["meta"]))["config"])
    model = BeatTCN(cfg, dropout=a.dropout)
    opt = torch.optim.Adam(model.parameters(), lr=a.lr)
    step, best = 0, float("inf")
    if last.exists():
        meta, mean, std = load_checkpoint(last, model, opt, rng)
        step, best = meta["step"], meta["best"]
        say(f"resumed from {last} at step {step} (best val loss {best:.4f})")
    else:
        mean, std = data.stats()
        if a.init:
            with np.load(a.init, allow_pickle=False) as z:
                start = {k[6:]: z[k] for k in z.files if k.startswith("param/")}
                mean, std = z["feature_mean"], z["feature_std"]  # the features the weights were trained on
            own = model.state_dict()
            taken = {k: torch.from_numpy(v) for k, v in start.items() if k in own and tuple(own[k].shape) == v.shape}
            model.load_state_dict(taken, strict=False)
            say(f"initialised {len(taken)} of {len(own)} tensors from {a.init}")
        say(f"new run: {len(data.train_ids)} train pieces ({data.frames(data.train_ids) / FPS / 3600:.2f} h), "
            f"{len(data.val_ids)} val ({data.frames(data.val_ids) / FPS / 3600:.2f} h); "
            f"{sum(p.numel() for p in model.parameters())} parameters; config {cfg.to_json()}")
    t_ck = time.time()
    run_loss, t_log = [], time.time()
    while step < a.steps:
        lr = a.lr * (0.02 + 0.98 * 0.5 * (1 + np.cos(np.pi * min(step, a.steps) / a.steps)))
        for g in opt.param_groups:
            g["lr"] = lr
        x, y, m, tt = batch(data, rng, a.batch, a.frames, mean, std, aug=a.augment, tempo_bins=cfg.tempo_bins)
        if cfg.tempo_bins:
            z, tz = model(x, m)
            loss = loss_fn(z, y, m) + a.tempo_weight * tempo_loss(tz, tt)
        else:
            loss = loss_fn(model(x), y, m)
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(model.parameters(), 5.0)
        opt.step()
        step += 1
        run_loss.append(float(loss.detach()))
        if step % 25 == 0:
            say(f"step {step} loss {np.mean(run_loss):.4f} lr {lr:.2e} ({(time.time() - t_log) / len(run_loss):.2f} s/step)")
            run_loss, t_log = [], time.time()
        if time.time() - t_ck > a.every * 60 or step == a.steps:
            vl, fb, fd, ta = validate(model, data, mean, std)
            if vl < best:
                best = vl
                save_checkpoint(a.checkpoints / "best.npz", model, opt, step, rng, mean, std, cfg, best,
                                {"val": [vl, fb, fd, ta]})
            save_checkpoint(last, model, opt, step, rng, mean, std, cfg, best, {"val": [vl, fb, fd, ta]})
            tempo_note = f", tempo within 4 % on {ta:.2f} of the pieces" if cfg.tempo_bins else ""
            say(f"checkpoint step {step}: val loss {vl:.4f} (best {best:.4f}), val beat F {fb:.3f}, "
                f"downbeat F {fd:.3f} (peak picking){tempo_note}")
            t_ck = time.time()
    say(f"finished at step {step}")


if __name__ == "__main__":
    main()
