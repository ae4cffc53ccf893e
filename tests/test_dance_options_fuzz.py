"""Any value of any `gpchoreo dance` option: exit code 0 or 2, never a traceback, memory bounded."""

import tracemalloc

import numpy as np
import pytest
import soundfile as sf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpchoreo.cli import main

_NUMBERS = (st.integers(-10 ** 20, 10 ** 20) | st.floats(allow_nan=True, allow_infinity=True)
            | st.sampled_from([0, 1, 2, 3, 4, 12, 13, 120, 1e308, -1]))
_OPTIONS = {
    "--seed": _NUMBERS, "--variety": _NUMBERS, "--zip": _NUMBERS, "--max-repeat": _NUMBERS,
    "--meter": _NUMBERS, "--bpm": _NUMBERS | st.sampled_from([60, 128, 400]), "--offset": _NUMBERS,
    "--downbeat-shift": _NUMBERS, "--audio-start-frame": _NUMBERS | st.sampled_from([0, 15, 600]),
    "--render": st.sampled_from(["sharp", "medoid", "centroid", "nope"]),
    "--keys": st.sampled_from(["full", "reduced", "x"]),
    "--model-name": st.text(max_size=25), "--pin": st.text(alphabet="0123456789=,-x", max_size=12),
}
_FLAGS = ["--no-structure"]
PEAK_LIMIT = 2 * 2 ** 30


@pytest.fixture(scope="module")
def song(tmp_path_factory):
    path = tmp_path_factory.mktemp("song") / "clicks.wav"
    sr = 22050
    t = np.arange(sr * 8) / sr
    sf.write(path, (0.5 * np.sin(2 * np.pi * 660 * t) * (np.mod(t, 0.469) < 0.03)).astype(np.float32), sr)
    return path


def _value(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)


# 15 examples: test_cli_fuzz draws dance options (and output paths) as well
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(chosen=st.dictionaries(st.sampled_from(sorted(_OPTIONS)), st.none(), max_size=5), data=st.data(),
       flags=st.lists(st.sampled_from(_FLAGS), max_size=1, unique=True))
def test_any_dance_options(song, tmp_path_factory, capsys, chosen, data, flags):
    out = tmp_path_factory.mktemp("out") / "d.vmd"
    argv = ["-q", "dance", str(song), "-o", str(out), *flags]
    if "--bpm" not in chosen and "--offset" not in chosen:
        argv += ["--bpm", "128"]           # keep most runs off the tracker: they test the options
    for name in chosen:
        argv.append(f"{name}={_value(data.draw(_OPTIONS[name], label=name))}")
    tracemalloc.start()
    try:
        try:
            rc = main(argv)
        except SystemExit as exc:          # argparse: a value of the wrong type
            rc = exc.code
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    err = capsys.readouterr().err
    assert rc in (0, 2), (argv, err)
    assert "Traceback" not in err, err
    assert peak < PEAK_LIMIT, (argv, peak)
    if rc == 2:
        assert err.strip().count("\n") == 0 and "error" in err, err
        assert not out.exists()
    else:
        assert out.stat().st_size > 100
