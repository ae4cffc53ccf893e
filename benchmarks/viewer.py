"""The web viewer against our own kinematics, on every shared dance, and its rendering speed.

Makes: README, "Checked against an independent player" and the Figures rows "web viewer (three.js r171) vs our FK +
IK" and "model-look video frame"; needs chromium and playwright.

::

    python benchmarks/viewer.py
    python benchmarks/viewer.py --times 2 --dances "dances/wavefile/*.vmd"   # a quick check

For each real dance (and two generated ones), the page (three.js r171 in headless Chromium) is posed at N evenly
spaced times and the world positions of センター, both 足ＩＫ, both wrists and both ankles are read back and
compared with our sampling + FK + leg IK (:func:`gpchoreo.body.kinematics.forward_kinematics`). The largest
error per dance is printed twice: with three.js's CCD at the model's own iteration count (factor 1) and at the
page's default (factor 10, chosen on the first generated dance only: tuned-on), and the dances over 0.05 units
are counted. The last lines time the frames of a model-look video.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA  # noqa: E402

BONES = ["センター", "左足ＩＫ", "右足ＩＫ", "左手首", "右手首", "左足首", "右足首"]
TOL = 0.05

def generated(path: Path, seed: int, bpm: float, seconds: float) -> Path:
    from gpchoreo.learn.style import load_default_style
    from gpchoreo.make.options import DanceOptions
    from gpchoreo.make.synth import synthesize
    from gpchoreo.music.beatgrid import BeatGrid

    motion, _ = synthesize(load_default_style(), BeatGrid.from_bpm(bpm, 0.23, 4, seconds), seconds,
                           DanceOptions(seed=seed))
    motion.to_vmd(path)
    return path

def compare(session, vmd: Path, model: Path, skeleton, n_times: int):
    """Largest error over the bones and times, per IK iteration factor {1, 10}."""
    from gpchoreo.body.motion import load_motion
    from gpchoreo.body.kinematics import forward_kinematics
    from gpchoreo.show.browser import open_page
    from gpchoreo.show.viewer import ViewerPage, start_server

    motion = load_motion(vmd)
    frames = np.linspace(0, motion.n_frames - 1, n_times).round().astype(int)
    ours, _ = forward_kinematics(motion.frames(0, motion.n_frames), skeleton)
    idx = [skeleton.index(b) for b in BONES]
    server, url = start_server(ViewerPage(motion=vmd, model=model))
    out = {}
    try:
        with open_page(url, t=0.0, physics=False, size=(320, 180), session=session) as page:
            for factor in (10, 1):
                if factor == 1:
                    page.evaluate("() => { for (const ik of window.gpchoreo.helper.objects.get("
                                  "window.gpchoreo.mesh).ikSolver.iks) ik.iteration /= 10; }")
                worst = 0.0
                for f in frames:
                    page.evaluate("t => window.gpchoreo.renderAt(t)", f / 30.0)
                    got = page.evaluate("n => window.gpchoreo.boneWorldPositions(n)", BONES)
                    err = np.linalg.norm(np.array([got[b] for b in BONES]) - ours[f, idx], axis=1)
                    worst = max(worst, float(err.max()))
                out[factor] = worst
    finally:
        server.shutdown()
        server.server_close()
    return out

def main(argv=None) -> int:
    import tempfile

    from gpchoreo.body.skeleton import load_skeleton
    from gpchoreo.show.browser import browser_session, find_browser

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--times", type=int, default=12)
    ap.add_argument("--model", default=str(DATA / "models" / "tsumi_miku_v4" / "tsumi_miku_v4.pmx"))
    ap.add_argument("--dances", default="dances/*/*.vmd")
    args = ap.parse_args(argv)
    browser = find_browser()
    if browser is None:
        print("no Chromium on PATH", file=sys.stderr)
        return 1
    model = Path(args.model)
    skeleton = load_skeleton(model)
    with tempfile.TemporaryDirectory() as tmp, browser_session(browser) as session:
        cases = [("generated seed 0 (tuned on)", generated(Path(tmp) / "g0.vmd", 0, 134.6, 30.0)),
                 ("generated seed 7, 96 BPM", generated(Path(tmp) / "g7.vmd", 7, 96.0, 30.0))]
        cases += [(p.relative_to(DATA).as_posix(), p) for p in sorted(DATA.glob(args.dances))]
        print(f"model {model.name}, {args.times} times per dance, tolerance {TOL}")
        print(f"{'dance':58s} {'factor 1':>9s} {'factor 10':>9s}")
        over = {1: 0, 10: 0}
        for name, vmd in cases:
            res = compare(session, vmd, model, skeleton, args.times)
            for k in over:
                over[k] += res[k] > TOL
            print(f"{name:58s} {res[1]:9.4f} {res[10]:9.4f}", flush=True)
        held_out = len(cases) - 1
        print(f"dances over {TOL}: factor 1: {over[1]} of {len(cases)}; factor 10: {over[10]} of {len(cases)} "
              f"({held_out} held out)")

        from gpchoreo.show.browser import open_page
        from gpchoreo.show.viewer import ViewerPage, start_server

        server, url = start_server(ViewerPage(motion=cases[0][1], model=model))
        try:
            with open_page(url, t=10.0, physics=True, size=(960, 540), session=session) as page:
                t0 = time.perf_counter()
                n = 60
                for k in range(n):
                    page.evaluate("t => window.gpchoreo.renderAt(t)", 10.0 + k / 30)
                    page.screenshot(type="png")
                dt = (time.perf_counter() - t0) / n
        finally:
            server.shutdown()
            server.server_close()
        print(f"model-look video frame (960x540, physics on, render + PNG screenshot): {dt:.3f} s")
    return 0

if __name__ == "__main__":
    sys.exit(main())
