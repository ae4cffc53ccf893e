"""Energy normalisation (make/energy.py): a dance moves about as much as its style's dancers."""

import numpy as np
import pytest

from gpchoreo.errors import ParameterError
from gpchoreo.make import energy
from gpchoreo.make.options import DanceOptions

WAVEFILE_BEATS = "reference_beats/songs__wavefile_short.beats"
WAVEFILE_START = 155


@pytest.fixture(scope="module")
def style():
    from gpchoreo.learn.style import load_default_style
    return load_default_style()


@pytest.fixture(scope="module")
def song_grid(data_dir):
    from gpchoreo.io.audio import load_audio
    from gpchoreo.music.beatgrid import read_grid
    samples, sr = load_audio(data_dir / "songs" / "wavefile_short.mp3")
    return read_grid(data_dir / WAVEFILE_BEATS), len(samples) / sr


def _danced_frames(grid, fps=30.0):
    bars = np.asarray(grid.bars)
    return int(np.ceil(WAVEFILE_START + bars[0, 0] * fps)), int(np.floor(WAVEFILE_START + bars[-1, 1] * fps))


def _dance(style, song_grid, **kw):
    from gpchoreo.make.synth import synthesize
    grid, duration = song_grid
    motion, _ = synthesize(style, grid, duration, DanceOptions(seed=0, audio_start_frame=WAVEFILE_START, **kw))
    return motion


def _evaluate_energy(motion, start, stop):
    """Energy as `gpchoreo evaluate` measures it (forward differences, its own FK call)."""
    from gpchoreo.measure import motion_metrics
    from gpchoreo.measure.evaluate import world_positions
    pos, _, _ = world_positions(motion.frames(start, stop))
    return motion_metrics.motion_energy(pos, motion.fps)


@pytest.mark.parametrize("factor", [0.8, 1.2])
def test_a_dance_lands_on_its_target_energy(style, song_grid, factor):
    """On WAVEFILE's song with its true grid: the built-in style's dance moves as much as the target
    asks (within the tolerance, measured the way evaluate measures it), where without the
    normalisation it moves at about the style's dancers' energy."""
    target = factor * energy.style_dancer_energy(style)
    start, stop = _danced_frames(song_grid[0])
    raw = _evaluate_energy(_dance(style, song_grid, energy=None), start, stop)
    got = _evaluate_energy(_dance(style, song_grid, energy=factor), start, stop)
    assert abs(raw / target - 1) > 0.1          # the case is not trivial
    assert abs(got / target - 1) < 1.5 * energy.TOLERANCE, (raw, got, target)


def test_a_smaller_factor_gives_a_calmer_dance(style, song_grid):
    start, stop = _danced_frames(song_grid[0])
    calm = _evaluate_energy(_dance(style, song_grid, energy=0.7), start, stop)
    lively = _evaluate_energy(_dance(style, song_grid, energy=1.3), start, stop)
    assert lively > 1.4 * calm, (calm, lively)


def test_the_styles_dancer_energy_is_the_median_over_its_dances(style):
    """Cross-check against a per-dance computation by hand (each member played at its own tempo,
    posed on the standard skeleton, evaluate's energy)."""
    from gpchoreo.measure import motion_metrics
    from gpchoreo.measure.evaluate import world_positions

    tempo = style.member_tempo()
    model = style.member_renderer()
    enc = style.encoder()
    dances = [s.get("dance_id") for s in style.metadata["sources"]]
    speeds = {}
    for d in sorted(set(dances)):
        srcs = [i for i, x in enumerate(dances) if x == d]
        members = np.flatnonzero(np.isin(style.member_source, srcs) & (style.member_twin < 0))[::4]
        per_bar = []
        for m in members:
            n = int(round(4 * 60 / tempo[m] * 30))
            pos, _, _ = world_positions(enc.inverse_transform(model(int(m), np.arange(n + 1) / n)))
            per_bar.append(motion_metrics.motion_energy(pos, 30.0))
        speeds[d] = np.mean(per_bar)
    assert len(speeds) >= 3
    assert energy.style_dancer_energy(style) == pytest.approx(np.median(list(speeds.values())), rel=0.06)


def test_scaling_a_move_scales_it_about_its_mean():
    phases = np.arange(8) / 8

    def model(k, ph):
        ph = np.asarray(ph)
        return np.stack([k + np.sin(2 * np.pi * ph), 2.0 + 0 * ph], axis=1)

    assert energy.scaled_model(model, 1.0, phases) is model
    big = energy.scaled_model(model, 1.3, phases)
    ph = np.linspace(0, 1, 13)
    np.testing.assert_allclose(big(3, ph), np.stack([3 + 1.3 * np.sin(2 * np.pi * ph), 2.0 + 0 * ph], 1),
                               atol=1e-12)


def test_the_scale_stays_within_its_bounds_and_corrects_once():
    assert energy.next_scale(10.0, [(1.0, 100.0)]) == energy.MIN_SCALE
    assert energy.next_scale(100.0, [(1.0, 10.0)]) == energy.MAX_SCALE
    # energy ~ scale ** 0.5: the secant step through two tries finds the scale exactly
    tried = [(1.0, 8.0), (0.8, 8.0 * 0.8 ** 0.5)]
    assert energy.next_scale(8.0 * 0.9 ** 0.5, tried) == pytest.approx(0.9)


@pytest.mark.parametrize("bad", [0, -1, 0.1, 5, float("nan"), float("inf"), "1"])
def test_bad_energy_factors_are_refused(bad):
    with pytest.raises(ParameterError, match="--energy"):
        DanceOptions(energy=bad)


def test_a_word_for_energy_is_one_line_and_exit_2(capsys, tmp_path):
    from gpchoreo.cli import main
    with pytest.raises(SystemExit) as exc:
        main(["dance", "song.wav", "-o", str(tmp_path / "a.vmd"), "--energy", "lively"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--energy" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_the_command_line_passes_the_factor_and_defaults_to_none():
    from gpchoreo.cli import build_parser
    from gpchoreo.commands.dance import dance_options
    parser = build_parser()
    assert dance_options(parser.parse_args(["dance", "s.wav", "-o", "a.vmd", "--energy", "0.7"])).energy == 0.7
    assert dance_options(parser.parse_args(["dance", "s.wav", "-o", "a.vmd"])).energy is None
