"""Where a generated dance loses energy: each step from a real training bar to the dance, measured.

The style trained on every shared dance but WAVEFILE (``benchmarks/quality.py``'s, cached in ``out/``)
dances wavefile_short.mp3 (its tracked grid, ``render="members"``, seeds 0-2; ``--join-scale``:
``DanceOptions.join_scale``). For every bar the members
played, the mean joint speed (units/s, body joints, the standard skeleton; as ``gpchoreo evaluate``'s
energy) is measured after each step:

1. the real training bar (its frames at its own tempo);
2. its GP curve as learned (posterior mean), horizontal trend added back;
3. the curve as stored (horizontal trend removed: the dancer keeps to the spot);
4. at the song's tempo with the tempo gain (``make/synth.py tempo_gain``), each bar alone;
5. the bars joined over the last beat (the blend), without phase shifts;
6. with the phase shifts (``align_moves``);
7. the dance as synthesised (floor and foot lock): ``synthesize`` itself.

Steps 1-4 are per bar and averaged over the played bars weighted by their frames; 5-7 are the
dance's frames inside its bars. Usage: ``python benchmarks/energy_loss.py [--seeds 0,1,2]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quality as Q  # noqa: E402


def _energy(encoder, poses, fps):
    """Mean joint speed of decoded poses, and the number of speed samples."""
    from gpchoreo.measure.evaluate import world_positions
    from gpchoreo.measure.motion_metrics import mean_joint_speed

    pos, _, _ = world_positions(encoder.inverse_transform(poses, fps=fps))
    s = mean_joint_speed(pos, fps)
    return float(s.sum()), len(s)


def _inside_bars(motion, plan, fps):
    """Energy of a motion's frames inside the song's bars (speed samples between two frames of one bar)."""
    from gpchoreo.measure.evaluate import world_positions
    from gpchoreo.measure.motion_metrics import mean_joint_speed

    pos, _, _ = world_positions(motion)
    s = mean_joint_speed(pos, fps)
    b = plan.bar
    ok = (b[:-1] >= 0) & (b[:-1] < b.max()) & (b[1:] >= 0) & (b[1:] < b.max())
    return float(s[ok].mean())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--join-scale", type=float, default=None, help="DanceOptions.join_scale (default: the package's)")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]

    import gpchoreo.make.synth as S
    from gpchoreo.io.audio import load_audio
    from gpchoreo.learn.gp_model import predict_from_grid
    from gpchoreo.learn.training import corpus_bars, TrainReport
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.music.tracking import track_beats

    style = Q.cached_style()
    encoder = style.encoder()
    fps = 30.0
    bars, owners, _, _ = corpus_bars(Q.training_entries(), encoder, TrainReport())
    by_key = {(int(o), b.index): b for o, b in zip(owners, bars)}
    tempo = style.member_tempo()
    horizontal = np.setdiff1d(np.arange(style.n_dims), _drift_cols(encoder))

    # every member's real bar energy, in one forward-kinematics pass (speed samples inside each bar only)
    keys = [(int(src), int(b)) for src, b in zip(style.member_source, style.member_bar)]
    member_energy = _bar_energies(encoder, [by_key[k].poses for k in keys], fps)
    cl = np.asarray(style.member_cluster)
    cluster_energy = np.array([member_energy[cl == c].mean() for c in range(style.n_clusters)])

    samples, sr = load_audio(Q.WAVEFILE_SONG)
    duration = len(samples) / sr
    grid = track_beats(samples, sr)

    captured = {}
    real_render = S.render_curves

    def spy(*a, **k):
        captured.update(args=a, kwargs=k)
        return real_render(*a, **k)

    picked = {"clusters": [], "members": []}
    steps = {n: [0.0, 0] for n in ("real", "gp", "stored", "tempo+gain", "blend", "shifts", "synth")}
    gains = []
    S.render_curves = spy
    try:
        for seed in seeds:
            extra = {} if args.join_scale is None else {"join_scale": args.join_scale}
            o = DanceOptions(seed=seed, audio_start_frame=Q.WAVEFILE_START, **extra)
            motion, _ = S.synthesize(style, grid, duration, o)
            a, k = captured["args"], captured["kwargs"]
            clusters, plan = a[1], a[2]
            members, gain, shifts = k["members"], k["gain"], k["shifts"]
            song_bars = np.asarray(S.fit_grid_to_song(grid, -o.audio_start_frame / fps, duration).bars)
            picked["clusters"].extend(cluster_energy[cl[members]])
            picked["members"].extend(member_energy[members])
            play = style.member_renderer(gain=gain)
            plain = style.member_renderer()
            for bi, m in enumerate(members):
                bar = by_key[(int(style.member_source[m]), int(style.member_bar[m]))]
                for name, poses in (
                        ("real", bar.poses),
                        ("gp", predict_from_grid(style.member_curves[m], style.member_lam[m],
                                                 style.member_noise_var[m], bar.phases)
                         + (bar.phases - 0.5)[:, None] * _only(bar.change, horizontal)[None, :]
                         + (bar.phases - 0.5)[:, None] * style.member_drift[m][None, :].astype(float)),
                        ("stored", plain(m, bar.phases))):
                    e, n = _energy(encoder, poses, fps)   # the bar's frames at its own tempo
                    steps[name][0] += e
                    steps[name][1] += n
                s0, s1 = song_bars[bi]
                n_song = max(2, int(round((s1 - s0) * fps)))
                e, n = _energy(encoder, play(m, np.arange(n_song) / n_song), fps)
                steps["tempo+gain"][0] += e
                steps["tempo+gain"][1] += n
                gains.append(1.0 if gain is None else float(gain[m]))
            for name, sh in (("blend", None), ("shifts", shifts)):
                poses = real_render(style, clusters, plan, "sharp", o.blend, members=members, gain=gain, shifts=sh)
                e = _inside_bars(encoder.inverse_transform(poses, fps=fps), plan, fps)
                steps[name][0] += e
                steps[name][1] += 1
            steps["synth"][0] += _inside_bars(motion, plan, fps)
            steps["synth"][1] += 1
    finally:
        S.render_curves = real_render

    print(f"energy (mean joint speed, units/s) of the played bars, wavefile_short.mp3 ({grid.tempo:.0f} BPM), "
          f"style without WAVEFILE, seeds {args.seeds}; median member tempo {np.median(tempo):.0f} BPM, "
          f"mean gain {np.mean(gains):.2f}")
    print(f"   selection: every member's real bar {member_energy.mean():.2f}; its cluster's member mean, "
          f"over the played bars' clusters {np.mean(picked['clusters']):.2f}; the played members "
          f"{np.mean(picked['members']):.2f} (per-bar means)")
    first = steps["real"][0] / steps["real"][1]
    prev = first
    for name, (tot, n) in steps.items():
        e = tot / n
        print(f"   {name:<11} {e:6.2f}  {e / first:6.1%} of real  step {e / prev - 1:+6.1%}")
        prev = e
    return 0


def _bar_energies(encoder, poses_list, fps):
    """Mean joint speed of each bar's frames, shape (n_bars,)."""
    from gpchoreo.measure.evaluate import world_positions
    from gpchoreo.measure.motion_metrics import mean_joint_speed

    lengths = np.array([len(p) for p in poses_list])
    pos, _, _ = world_positions(encoder.inverse_transform(np.concatenate(poses_list), fps=fps))
    s = mean_joint_speed(pos, fps)
    ends = np.cumsum(lengths)
    starts = ends - lengths
    return np.array([s[a:b - 1].mean() for a, b in zip(starts, ends)])


def _drift_cols(encoder):
    from gpchoreo.learn.training import drift_columns
    return drift_columns(encoder)


def _only(v, cols):
    out = np.zeros_like(np.asarray(v, dtype=float))
    out[cols] = np.asarray(v, dtype=float)[cols]
    return out


if __name__ == "__main__":
    sys.exit(main())
