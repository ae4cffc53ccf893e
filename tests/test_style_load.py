"""A style file from anywhere: every array finite and signed, the metadata typed, refused with its name."""

import io
import json
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpchoreo.errors import GpchoreoError, InvalidFileError
from gpchoreo.learn.style import ARRAYS, DERIVED, default_style_path, load_style
from gpchoreo.make.options import DanceOptions
from gpchoreo.make.synth import synthesize
from gpchoreo.music.beatgrid import BeatGrid


def _parts():
    with np.load(default_style_path(), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays.pop("metadata").tobytes().decode("utf-8"))
    return arrays, meta


def _write(path, arrays, meta, compress: bool = True):
    buf = io.BytesIO()
    payload = dict(arrays)
    payload["metadata"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    (np.savez_compressed if compress else np.savez)(buf, **payload)
    path.write_bytes(buf.getvalue())
    return path


def _array_edit(name, index, value):
    def edit(arrays, meta):
        a = arrays[name].copy()
        a.reshape(-1)[index] = value
        arrays[name] = a
    return edit


def _meta_edit(keys, value):
    def edit(arrays, meta):
        d = meta
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
    return edit


CASES = {
    "NaN member_drift": (_array_edit("member_drift", 7, np.nan), "member_drift"),
    "NaN transitions": (_array_edit("transitions", 3, np.nan), "transitions"),
    "inf centroid_drift": (_array_edit("centroid_drift", 0, np.inf), "centroid_drift"),
    "zero lam": (_array_edit("lam", 0, 0.0), "lam"),
    "zero feature_scale": (_array_edit("feature_scale", 2, 0.0), "feature_scale"),
    "negative spread": (_array_edit("spread", 1, -1.0), "spread"),
    "negative transitions": (_array_edit("transitions", 0, -2.0), "transitions"),
    "negative member_noise_var": (_array_edit("member_noise_var", 0, -1e-3), "member_noise_var"),
    "phases out of order": (_array_edit("phases", 3, 0.9), "phases"),
    "sources is a number": (_meta_edit(["sources"], 5), "sources"),
    "a source's tempo is text": (_meta_edit(["sources", 0, "tempo_bpm"], "fast"), "tempo_bpm"),
    "credits is text": (_meta_edit(["credits"], "hino"), "credits"),
    "encoder bones is a number": (_meta_edit(["encoder", "bones"], 5), "encoder.bones"),
    "encoder schema unknown": (_meta_edit(["encoder", "schema"], 99), "encoder"),
    "encoder drops a bone": (_meta_edit(["encoder", "bones"], ["センター", "上半身"]), "encoder makes"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_broken_style_is_refused_at_load_with_its_name(tmp_path, case):
    edit, expected = CASES[case]
    arrays, meta = _parts()
    edit(arrays, meta)
    path = _write(tmp_path / "broken.npz", arrays, meta)
    with pytest.raises(InvalidFileError) as info:
        load_style(path)
    assert str(info.value).startswith(str(path)) and expected in str(info.value), str(info.value)


def test_the_dance_command_refuses_it_before_decoding_the_song(tmp_path, capsys):
    from gpchoreo.cli import main

    arrays, meta = _parts()
    _meta_edit(["sources"], 5)(arrays, meta)
    style = _write(tmp_path / "s.npz", arrays, meta)
    # the "song" is not even audio: the style's error must come first
    (tmp_path / "song.mp3").write_bytes(b"not audio")
    assert main(["-q", "dance", str(tmp_path / "song.mp3"), "--style", str(style), "-o", str(tmp_path / "a.vmd")]) == 2
    err = capsys.readouterr().err
    assert "s.npz" in err and "sources" in err and err.count("\n") == 1


_JSON = st.recursive(st.none() | st.booleans() | st.integers(-10 ** 20, 10 ** 20) | st.floats() | st.text(max_size=5),
                     lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=5), c, max_size=3),
                     max_leaves=6)
_GRID = BeatGrid.from_bpm(120, offset=0.5, meter=4, duration=4.5)   # two bars: the fuzzed values get played
_ARRAYS, _META = _parts()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(target=st.sampled_from(sorted(set(ARRAYS) - set(DERIVED)) + ["meta"]), index=st.integers(0, 10 ** 6),
       value=st.floats(allow_nan=True, allow_infinity=True) | st.integers(-5, 5), field=st.data(), junk=_JSON)
def test_fuzzed_styles_load_or_refuse_and_a_loaded_one_dances(tmp_path, target, index, value, field, junk):
    arrays = {k: v.copy() for k, v in _ARRAYS.items()}
    meta = json.loads(json.dumps(_META))
    if target == "meta":
        keys = field.draw(st.sampled_from([["sources"], ["credits"], ["name"], ["n_bars"], ["encoder"],
                                           ["encoder", "bones"], ["encoder", "fold"], ["sources", 0],
                                           ["sources", 0, "dance_id"], ["sources", 0, "tempo_bpm"]]))
        _meta_edit(keys, junk)(arrays, meta)
    else:
        a = arrays[target]
        if a.size:
            flat = a.reshape(-1).copy()
            if a.dtype.kind != "f":   # an index array: any whole number it can hold
                value = int(value) if np.isfinite(value) and abs(value) < 2 ** 31 else -1
            with np.errstate(over="ignore"):
                flat[index % flat.size] = value
            arrays[target] = flat.reshape(a.shape)
    path = _write(tmp_path / "fuzz.npz", arrays, meta, compress=False)   # the values are fuzzed, not the zip
    try:
        style = load_style(path)
    except InvalidFileError as exc:
        assert str(exc).startswith(str(path))
        return
    try:
        synthesize(style, _GRID, 4.5, DanceOptions(seed=1))
    except GpchoreoError:
        pass   # a one-line user error is fine; anything else would be a crash


def test_a_zip_that_is_no_style(tmp_path):
    p = tmp_path / "z.npz"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("hello.txt", "hi")
    with pytest.raises(InvalidFileError, match="z.npz.*missing"):
        load_style(p)
