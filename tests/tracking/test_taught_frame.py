"""A taught tracker's frame: what it shares and leaves out gives the maps, masks and appearance of the
straightforward computation; the opt-in frame levers (a cheaper resize, a reduced-resolution decode)."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.readers import read_rgb
from brainprog.programs.json_form import program_from_dict
from brainprog.programs.run import detect
from brainprog.protocol.teaching import read_teaching_frames, teach
from brainprog.tracking.appearance import AppearanceModel
from brainprog.tracking.attention import Attention, Combination, Gate, TaughtModel, normalised
from brainprog.tracking.trackers import make_tracker, track

RESOLUTION = (214, 120)
SHARING = {
    # both read the visual map abs_sub(Ig, Ik) (EVO_O) and VM_I; the second reads Iap
    "bu": {
        "EVO_O": ["abs_sub", "Ig", "Ik"],
        "EVO_C": "Ir",
        "EVO_S": "Ib",
        "EFI": ["add", "CM_O", ["sub", "CM_I", "Dx_CM_C"]],
    },
    "evolved": {
        "EVO_O": ["abs_sub", "Ig", "Ik"],
        "EVO_C": ["sub", "Iap", "Ib"],
        "EVO_S": "Is",
        "EFI": ["abs_add", "CM_O", ["add", "CM_S", ["abs_sub", "CM_C", "CM_I"]]],
    },
}


def _program(trees: dict):
    return program_from_dict({"format": "brainprog-program", "version": 1, "trees": trees}).program


@pytest.fixture(scope="module")
def taught(swan):
    """Frames 0-4 of the sample swan at 214x120 and their masks."""
    return read_teaching_frames(swan, (0, 1, 2, 3, 4))


@pytest.fixture(scope="module", params=["written", "evolved"])
def model(request, taught):
    """A model whose two programs share visual maps (written here), and one ``teach`` evolved for a second."""
    if request.param == "evolved":
        return teach(taught, budget_seconds=1.0, seed=3, jobs=1, population=8)
    return TaughtModel(
        appearance=AppearanceModel.fit(taught.images, taught.masks, space="hsv"),
        programs={name: _program(trees) for name, trees in SHARING.items()},
        params=StreamParams(),
        resolution=RESOLUTION,
        area=float(np.mean([mask.sum() for mask in taught.masks])),
    )


def _small(rgb: np.ndarray) -> np.ndarray:
    return cv2.resize(rgb, RESOLUTION, interpolation=cv2.INTER_AREA)


@pytest.mark.parametrize("mode", ["ensemble", "bu", "evolved", "td"])
def test_maps_are_each_programs_own_detection(model, swan, mode):
    """One stack of visual maps and one CM memo for both programs: each map as its program's own run."""
    attention = Attention(model, combination=Combination(mode=mode))
    for frame in list(swan)[5:25:4]:
        small = _small(frame.rgb)
        td = model.appearance.back_project(small)
        expected = {"td": td} if mode in ("ensemble", "td") else {}
        for name in ("bu", "evolved"):
            if mode in ("ensemble", name):
                found = detect(model.programs[name], small, model.params, appearance=td)
                expected[name] = normalised(found.saliency, small.shape[:2])
        for maps in (attention.maps(small), attention.maps(small, index=model.appearance.quantised(small))):
            assert maps.keys() == expected.keys()
            for name, values in expected.items():
                np.testing.assert_array_equal(maps[name], values, err_msg=name)


def test_the_appearance_bins_given_are_the_bins_computed(model, swan, taught):
    image, mask = taught.images[2], taught.masks[2]
    index = model.appearance.quantised(image)
    np.testing.assert_array_equal(
        model.appearance.back_project(image, index=index), model.appearance.back_project(image)
    )
    given, computed = model.appearance.copy(), model.appearance.copy()
    given.update(image, mask, index=index)
    computed.update(image, mask)
    np.testing.assert_array_equal(given.object, computed.object)
    np.testing.assert_array_equal(given.background, computed.background)


def test_the_frame_mask_is_the_region_resized_by_nearest_neighbour(model, swan):
    """A frame's mask is its region at the model's resolution, upsampled as cv2.resize(INTER_NEAREST) does.

    Ungated, a search on the full frame and one on its resized copy find the same region."""
    frames = list(swan)[5:]
    full, small = (Attention(model, gate=Gate(enabled=False)) for _ in range(2))
    box = frames[0].truth.box
    full.start(box, (854, 480))
    small.start(
        tuple(v * RESOLUTION[0] / 854 if i % 2 == 0 else v * RESOLUTION[1] / 480 for i, v in enumerate(box)), RESOLUTION
    )
    measured = 0
    for frame in frames[1:]:
        on_full, on_small = full.measure(frame.rgb, None), small.measure(_small(frame.rgb), None)
        assert (on_full is None) == (on_small is None)
        if on_full is None:
            continue
        measured += 1
        assert on_small.mask.shape == RESOLUTION[::-1] and on_full.mask.shape == (480, 854)
        upsampled = cv2.resize(on_small.mask.view(np.uint8), (854, 480), interpolation=cv2.INTER_NEAREST).view(bool)
        np.testing.assert_array_equal(on_full.mask, upsampled)
    assert measured >= 10


def _steps(tracker, frames):
    return [(s.position, s.box, s.lost, s.mode, s.mask) for _, s in track(tracker, frames, start_frame=5)]


def test_frames_given_at_the_models_resolution_report_in_frame_pixels(model, swan):
    """``frame_size``: a frame already at the model's resolution (here the exact INTER_AREA copy) is not
    resized, and the tracker reports what it reports on the full frame."""
    frames = list(swan)
    small = [replace(frame, rgb=_small(frame.rgb)) for frame in frames]
    exact = _steps(make_tracker("open", attention=Attention(model)), frames)
    given = _steps(make_tracker("open", attention=Attention(model, frame_size=(854, 480))), small)
    assert len(exact) == len(given) == 20
    for one, other in zip(exact, given):
        assert one[:4] == other[:4]
        np.testing.assert_array_equal(one[4], other[4])


def _inside_rate(steps, frames) -> float:
    truth = {frame.index: frame.truth.mask for frame in frames}
    points = [(index, s[0]) for index, s in enumerate(steps, start=5) if s[0] is not None]
    return np.mean([truth[i][int(round(y)), int(round(x))] for i, (x, y) in points])


def test_the_levers_follow_the_swan_with_other_maps(model, swan, sample_dir):
    frames = list(swan)
    files = sorted((sample_dir / "davis2016-blackswan" / "frames").glob("*.jpg"))
    reduced = [replace(frame, rgb=read_rgb(path, reduction=4)) for frame, path in zip(frames, files)]
    assert reduced[0].rgb.shape == (120, 214, 3)
    td = Combination(mode="td")  # the appearance map alone: the evolved model had one second
    runs = {
        "linear": _steps(make_tracker("open", attention=Attention(model, combination=td, resize="linear")), frames),
        "reduced": _steps(
            make_tracker("open", attention=Attention(model, combination=td, frame_size=(854, 480))), reduced
        ),
    }
    for steps in runs.values():
        assert len(steps) == 20 and _inside_rate(steps, frames) >= 0.9
        assert all(s[4] is None or s[4].shape == (480, 854) for s in steps)
    small = _small(frames[7].rgb)
    assert not np.array_equal(cv2.resize(frames[7].rgb, RESOLUTION, interpolation=cv2.INTER_LINEAR), small)
    assert not np.array_equal(reduced[7].rgb, small)


def test_bad_lever_values_name_the_option(model, sample_dir):
    with pytest.raises(ValueError, match="frame resize 'cubic'"):
        Attention(model, resize="cubic")
    with pytest.raises(ValueError, match="reduction must be one of 1, 2, 4, 8, got 3"):
        read_rgb(sample_dir / "davis2016-blackswan" / "frames" / "00000.jpg", reduction=3)


def test_track_and_teach_take_the_frame_resize(tmp_path, model, sample_dir, capsys):
    from brainprog.cli import main
    from brainprog.tracking.attention import save_model

    video = str(sample_dir / "davis2016-blackswan")
    path = save_model(tmp_path / "model.json", model)
    out = tmp_path / "linear"
    argv = ["track", "--model", str(path), "--video", video, "--start-frame", "5", "--no-video"]
    assert main([*argv, "--frame-resize", "linear", "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["frame_resize"] == "linear"
    capsys.readouterr()
    assert main([*argv, "--frame-resize", "cubic", "--out", str(tmp_path / "cubic")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--frame-resize" in err and "'cubic'" in err and "\n" not in err
    assert not (tmp_path / "cubic").exists()
    assert main(["track", "--program", "itti", "--video", video, "--frame-resize", "linear"]) == 2
    assert "--frame-resize applies to a taught model" in capsys.readouterr().err
    teach = ["teach", "--video", video, "--frames", "0-4", "--out", str(tmp_path / "taught"), "--frame-resize", "x"]
    assert main(teach) == 2
    err = capsys.readouterr().err.strip()
    assert "--frame-resize" in err and "'x'" in err and "\n" not in err and not (tmp_path / "taught").exists()
