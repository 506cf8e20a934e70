"""The class chain (``brainprog chain``): leave one sequence out, evolve, then track the left-out one with no box.

Three short sequences cut from the shipped swan stand in for a class; the programs are tiny (4 programs,
1 generation, 64x48), so the chain runs in seconds. What is checked: every left-out sequence is tracked by
the program of the fold that never saw it, beside the references; the same seed gives the same tables;
bad splits are one line and exit 2 with nothing written.
"""

import csv
import importlib.util
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from brainprog.ads.saliency import StreamParams
from brainprog.datasets.augment import Augmentation, augmented
from brainprog.datasets.folds import read_folds_csv
from brainprog.errors import ConfigError
from brainprog.paths import checkout_root
from brainprog.programs.files import load_program_file
from brainprog.programs.json_form import program_to_dict
from brainprog.protocol.chain import left_out, load_chain_config, run_chain
from brainprog.protocol.config import config_from_dict
from brainprog.protocol.results import ResultsFolder
from brainprog.tracking.attention import GAZE_POINTS
from brainprog.tracking.detectors import load_detectors, measure_detection, resolve_detector
from brainprog.tracking.prior import PredictionPrior
from brainprog.tracking.trackers import tracker_for

SEQUENCES = ("cut-a", "cut-b", "cut-c")


@pytest.fixture(scope="module")
def videos(sample_dir, tmp_path_factory):
    """Three sequences of 5 swan frames each (frames 0-4, 8-12, 16-20), with their masks."""
    root = tmp_path_factory.mktemp("videos")
    swan = sample_dir / "davis2016-blackswan"
    for number, name in enumerate(SEQUENCES):
        for part, suffix in (("frames", ".jpg"), ("masks", ".png")):
            (root / name / part).mkdir(parents=True)
            for index in range(8 * number, 8 * number + 5):
                shutil.copy(swan / part / f"{index:05d}{suffix}", root / name / part)
    return root


def chain_config(path, videos, *, sequences=SEQUENCES, folds=None, chain='tracker = "closed"\n'):
    listed = ", ".join(f'"{name}"' for name in sequences)
    path.write_text(
        f'name = "tiny_chain"\nseed = 3\n\n[data]\nkind = "frames"\npath = "{videos}"\nsequences = [{listed}]\n'
        f"resolution = [64, 48]\nfolds = {folds or len(sequences)}\nframe_step = 4\n\n"
        f"[protocol]\nruns_per_fold = 1\npixel_classifier = false\n\n[gp]\npopulation = 4\ngenerations = 1\n\n"
        f"[chain]\n{chain}"
    )
    return path


def rows(path):
    with path.open() as handle:
        return [{k: v for k, v in row.items() if k != "fps"} for row in csv.DictReader(handle)]


def test_chain_tracks_each_left_out_sequence_with_the_program_that_never_saw_it(run_cli, videos, tmp_path):
    config = chain_config(tmp_path / "tiny_chain.toml", videos)
    out = tmp_path / "first"
    code, lines = run_cli("chain", config, "--out", out, "--quiet")
    assert code == 0, lines
    mapping, groups = read_folds_csv(out / "folds.csv")
    fold_of = {groups[item]: fold for item, fold in mapping.items()}
    assert sorted(fold_of) == list(SEQUENCES) and sorted(fold_of.values()) == [0, 1, 2]  # one sequence per fold
    table = rows(out / "chain.csv")
    oracles = ["oracle: truth box", "oracle: truth centroid", "oracle: truth mask"]
    trackers = ["evolved", "itti-koch", "frozen detection", "csrt", "frozen box", "frame centre", *oracles]
    assert [(r["sequence"], r["tracker"]) for r in table] == [
        *((s, t) for s in SEQUENCES for t in trackers),
        *(("mean", t) for t in trackers),
    ]
    for sequence in SEQUENCES:  # the truth tops every measure the chain reports
        scored = {r["tracker"]: r for r in table if r["sequence"] == sequence}
        for key in ("otb_precision_20px", "otb_success_auc", "davis_j", "inside_rate"):
            assert all(float(r[key]) <= float(scored["oracle: truth mask"][key]) for r in scored.values()), key
        best = float(scored["oracle: truth centroid"]["centroid_precision_20px"])
        assert all(float(r["centroid_precision_20px"]) <= best for r in scored.values())
    for sequence, fold in fold_of.items():
        tracked = (out / "track" / sequence / "summary.json").read_text()
        assert f"fold{fold}/run0/best.json" in tracked  # the program of the fold that left it out
        trained = (out / f"fold{fold}" / "run0" / "config.json").read_text()
        assert f'"fold": {fold}' in trained
    assert "## Per left-out sequence" in (out / "chain.md").read_text()

    again = tmp_path / "again"
    assert run_cli("chain", config, "--out", again, "--quiet")[0] == 0
    assert rows(again / "chain.csv") == table  # the same seed, the same chain
    assert (again / "fold0" / "run0" / "best.txt").read_text() == (out / "fold0" / "run0" / "best.txt").read_text()

    assert run_cli("chain", config, "--out", out, "--quiet", "--resume")[0] == 0  # the runs kept, tracked afresh
    assert rows(out / "chain.csv") == table


def test_a_sequence_of_the_split_that_does_not_exist_is_one_line(run_cli, expect_one_line, videos, tmp_path):
    config = chain_config(tmp_path / "bad.toml", videos, sequences=("cut-a", "cut-b", "cut-z"))
    out = tmp_path / "out"
    expect_one_line(run_cli("chain", config, "--out", out), "data.sequences", "'cut-z'")
    assert not out.exists()


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"folds": 2}, "data.folds must equal the number of data.sequences (3)"),
        ({"sequences": ("cut-a",), "folds": 2}, "at least two data.sequences"),
        ({"chain": "tracker = 'csrt'\n"}, "chain.tracker"),
        ({"chain": "gate = 1\n"}, "unknown key 'chain.gate'"),
        ({"chain": "gaze = 'nose'\n"}, "chain.gaze must be one of centroid, peak"),
        ({"chain": "select = 'best'\n"}, "chain.select must be one of train, held_out, committee"),
        ({"chain": "window = -0.1\n"}, "chain.window must lie in [0, 10]"),
        (
            {"sequences": ("cut-a", "cut-b"), "chain": "select = 'held_out'\n"},
            "chain.select = 'held_out' holds a training sequence out: it needs at least three data.sequences",
        ),
    ],
)
def test_a_bad_chain_config_is_one_line(run_cli, expect_one_line, videos, tmp_path, changes, needle):
    config = chain_config(tmp_path / "bad.toml", videos, **changes)
    expect_one_line(run_cli("chain", config, "--out", tmp_path / "out"), str(config), needle)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("select", ["held_out", "committee"])
def test_a_held_out_choice_is_made_on_sequences_the_left_out_one_is_not(run_cli, videos, tmp_path, select):
    """Each left-out sequence's experiment holds the others out in turn and never reads the left-out one; the
    program is its best run by held-out F (the committee: each held-out sequence's best); the same seed, the
    same chain."""
    config = (
        chain_config(tmp_path / "held.toml", videos, chain=f'select = "{select}"\nreferences = false\n')
        .read_text()
        .replace("runs_per_fold = 1", "runs_per_fold = 2")
    )
    (tmp_path / "held.toml").write_text(config)
    out = tmp_path / "first"
    code, lines = run_cli("chain", tmp_path / "held.toml", "--out", out, "--quiet")
    assert code == 0, lines
    assert not (out / "experiment.json").exists()  # no experiment over every sequence
    for sequence in SEQUENCES:
        inner = ResultsFolder(out / "held_out" / sequence)
        mapping, groups = read_folds_csv(inner.folds_csv)
        assert sorted(set(groups.values())) == sorted(set(SEQUENCES) - {sequence})
        runs = inner.runs()
        assert len(runs) == 4  # two held-out sequences x two runs
        best = {
            group: max((r for r in runs if r.group == group), key=lambda r: r.summary["test_f"]) for group in (0, 1)
        }
        tracked = json.loads((out / "track" / sequence / "summary.json").read_text())["program"]
        if select == "held_out":
            chosen = max(best.values(), key=lambda r: r.summary["test_f"])
            assert tracked == str(chosen.program)
        else:
            committee = load_program_file(out / "held_out" / sequence / "committee.json")
            assert tracked == str(out / "held_out" / sequence / "committee.json")
            assert [program_to_dict(m.program) for m in committee.members] == [
                program_to_dict(load_program_file(best[group].program).program) for group in (0, 1)
            ]
    assert "held-out F" in (out / "chain.md").read_text()
    again = tmp_path / "again"
    assert run_cli("chain", tmp_path / "held.toml", "--out", again, "--quiet")[0] == 0
    assert rows(again / "chain.csv") == rows(out / "chain.csv")


def test_fitness_weights_may_not_add_beyond_one():
    with pytest.raises(ConfigError, match="at most 1"):
        config_from_dict({"fitness": {"peak_weight": 0.6, "centroid_weight": 0.5}})


def test_altered_copies_keep_the_mask_on_the_object_and_follow_the_seed(sample_dir):
    """A white square on black, its mask the square: in every copy the mask still covers the bright pixels."""
    rgb = np.zeros((60, 80, 3), np.uint8)
    rgb[20:40, 30:50] = 255
    mask = rgb[..., 0] > 0
    params = Augmentation(copies=6, blur=0.0, brightness=0.0)
    images, masks = augmented([rgb], [mask], params, rng=11)
    assert len(images) == 7 and images[0] is rgb
    moved = 0
    for image, copy in zip(images[1:], masks[1:]):
        bright = image[..., 0] > 127
        assert copy.any() and (bright == copy).mean() > 0.97
        moved += not np.array_equal(copy, mask)
    assert moved == 6
    again, _ = augmented([rgb], [mask], params, rng=11)
    assert all(np.array_equal(a, b) for a, b in zip(images, again))


def test_the_prediction_prior_picks_the_salient_place_near_the_prediction():
    """Two equal blobs: without a prior the proto-object is one of them; with it, the one expected."""
    rgb = np.full((120, 160, 3), 40, np.uint8)
    rgb[50:70, 20:40] = (250, 30, 30)
    rgb[50:70, 120:140] = (250, 30, 30)
    prior = PredictionPrior(resolve_detector("itti", resolution=None))
    for expected, side in (((30.0, 60.0), slice(0, 80)), ((130.0, 60.0), slice(80, 160))):
        prior.expect(expected)
        found = prior.detect(rgb).proto_object
        assert found[:, side].sum() > 0.9 * found.sum()


def test_the_gate_keeps_the_map_near_the_prediction_and_the_centre_start_only_the_first_detection():
    """Two equal blobs, one central: the gate around the far one keeps only it; the centre start picks the central
    one before the first position and then leaves the map as it is."""
    rgb = np.full((120, 160, 3), 40, np.uint8)
    rgb[50:70, 70:90] = (250, 30, 30)
    rgb[50:70, 130:150] = (250, 30, 30)
    detector = resolve_detector("itti", resolution=None)
    gated = PredictionPrior(detector, sigma=None, window=0.15)
    gated.expect((140.0, 60.0))
    found = gated.detect(rgb).proto_object
    assert found[:, 110:].sum() == found.sum() > 0
    start = PredictionPrior(detector, sigma=None, centre_start=True)
    first = start.detect(rgb).proto_object
    assert first[:, 60:100].sum() > 0.9 * first.sum()
    start.expect((140.0, 60.0))
    assert np.array_equal(start.detect(rgb).proto_object, detector.detect(rgb).proto_object)
    tracker = tracker_for("closed", (detector, None), (160, 120), window=0.15, centre_start=True)
    assert 60 <= tracker.update(rgb).position[0] < 100  # it starts on the central blob
    with pytest.raises(ValueError, match="window must lie in"):
        PredictionPrior(detector, window=0.0)


def test_a_bp_tracker_with_gaze_at_the_peak_follows_the_proto_objects_peak(swan):
    """A bright square joined to a dim wide band: the proto-object takes in both, so its centroid leaves the
    square; the peak gaze stays on it, and on the swan it is the detection's own peak."""
    rgb = np.full((120, 160, 3), 40, np.uint8)
    rgb[40:80, 10:150] = (120, 40, 40)
    rgb[50:70, 10:30] = (255, 0, 0)
    detectors = (resolve_detector("itti", resolution=None), None)
    found = measure_detection(detectors[0].detect(rgb))
    assert found.peak is not None and found.mask[int(found.peak[1]), int(found.peak[0])]
    assert 10 <= found.peak[0] < 30 and not 10 <= found.position[0] < 30
    points = {gaze: tracker_for("open", detectors, (160, 120), gaze=gaze).update(rgb).position for gaze in GAZE_POINTS}
    assert points["peak"] == found.peak and points["centroid"] == pytest.approx(found.position)
    frame = next(iter(swan))
    detector = load_detectors("itti")
    detection = detector[0].detect(frame.rgb)
    estimate = tracker_for("closed", detector, swan.size, gaze="peak").update(frame.rgb)
    assert estimate.position == tuple(float(v) for v in detection.peak)
    with pytest.raises(ValueError, match="gaze must be one of"):
        tracker_for("closed", detector, swan.size, gaze="nose")


def test_the_warm_start_benchmark_starts_each_sequence_from_the_program_that_left_it_out(videos, tmp_path):
    """benchmarks/teach_track.py --from a chain folder: each sequence its own fold's program, others refused."""
    config, tracking = load_chain_config(
        chain_config(tmp_path / "tiny_chain.toml", videos, chain="references = false\n")
    )
    run_chain(config, tracking, tmp_path / "chain", quiet=True)
    spec = importlib.util.spec_from_file_location("teach_track", checkout_root() / "benchmarks" / "teach_track.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    starts = script.warm_starts(tmp_path / "chain", ["cut-a", "cut-c"])
    for sequence, (fold, program) in left_out(ResultsFolder(tmp_path / "chain")).items():
        if sequence in starts:
            expected = [program_to_dict(load_program_file(program).program)]
            assert [program_to_dict(p) for p in starts[sequence]] == expected
            assert f"fold{fold}" in str(program)
    assert sorted(starts) == ["cut-a", "cut-c"] and script.warm_starts(None, ["cut-a"]) == {}
    with pytest.raises(SystemExit, match="not cut-z"):
        script.warm_starts(tmp_path / "chain", ["cut-a", "cut-z"])


def test_the_itti_koch_reference_takes_the_configs_stream_settings():
    detector, native = load_detectors("itti", resolution=(64, 48), params=StreamParams(proto_threshold=0.5))
    assert detector.params.proto_threshold == native.params.proto_threshold == 0.5
    assert load_detectors("itti", resolution=(64, 48))[0].params == StreamParams()


def test_the_levers_pick_each_folds_program_by_training_f_among_k_seeds(monkeypatch):
    """Two seeds: k = 1 is the plain mean; k = 2 takes, per sequence, the seed of the higher training F."""
    monkeypatch.syspath_prepend(str(checkout_root() / "benchmarks"))
    spec = importlib.util.spec_from_file_location("chain_levers", checkout_root() / "benchmarks" / "chain_levers.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    frame = pd.DataFrame(
        [
            {"lever": "base", "seed": seed, "sequence": sequence, "tracker": "evolved", "train_f": train_f}
            | {"test_f": inside, "inside_rate": inside, "centroid_precision_20px": inside / 2}
            for seed, sequence, train_f, inside in [
                (1, "a", 0.5, 1.0),
                (2, "a", 0.4, 0.0),
                (1, "b", 0.1, 0.2),
                (2, "b", 0.3, 0.6),
            ]
        ]
    )
    table = script.selection_markdown(frame)
    assert "| base | 0.450 / 0.225 | 0.800 / 0.400 | 0.51 | 1.00 | – |" in table


def test_the_tail_benchmark_cuts_each_sequence_into_its_first_two_thirds_and_its_last_third(
    monkeypatch, videos, tmp_path
):
    """benchmarks/chain_tail.py: the heads the evolution sees and the tails the choice is made on share no frame."""
    monkeypatch.syspath_prepend(str(checkout_root() / "benchmarks"))
    spec = importlib.util.spec_from_file_location("chain_tail", checkout_root() / "benchmarks" / "chain_tail.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    head, tail = script.cut(videos, SEQUENCES, tmp_path)
    for sequence in SEQUENCES:
        frames = sorted(p.name for p in (videos / sequence / "frames").iterdir())
        for part, expected in ((head, frames[:4]), (tail, frames[4:])):  # 5 frames: 4 and 1
            assert sorted(p.name for p in (part / sequence / "frames").iterdir()) == expected
            masks = sorted(p.stem for p in (part / sequence / "masks").iterdir())
            assert masks == [name.removesuffix(".jpg") for name in expected]
