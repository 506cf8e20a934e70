"""Teach, then track on the shipped sample swan: appearance model, Iap terminal, attention, scorer, CLI."""

from __future__ import annotations

import importlib.util
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from brainprog.ads.saliency import ImageTerminals, StreamParams
from brainprog.cli import main
from brainprog.datasets.videos import GroundTruth
from brainprog.errors import DataError, ProgramError
from brainprog.evolution.engine import evolve
from brainprog.evolution.evaluator import Evaluator
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.stacks import ImageStack
from brainprog.evolution.variation import mutate_point, random_program
from brainprog.geometry import mask_centroid
from brainprog.primitives.catalogue import APPEARANCE
from brainprog.programs.committee import Committee
from brainprog.programs.export import program_python
from brainprog.programs.files import load_program_file, save_committee_file
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.run import detect
from brainprog.protocol.teach_video import warm_start
from brainprog.protocol.teaching import parse_frames, read_teaching_frames, teach
from brainprog.safety import MAX_GENERATIONS
from brainprog.tracking.appearance import AppearanceModel, load_appearance, quantise, save_appearance
from brainprog.tracking.attention import Attention, Combination, Gate, energy, load_model, save_model
from brainprog.tracking.field import FieldParams
from brainprog.tracking.scoring import score_frame, summarize
from brainprog.tracking.trackers import TrackStep, make_tracker, track

SWAN = "davis2016-blackswan"


@pytest.fixture(scope="module")
def taught(swan):
    """Frames 0-4 of the sample swan at 214x120 and their masks."""
    return read_teaching_frames(swan, (0, 1, 2, 3, 4))


@pytest.fixture(scope="module")
def model(taught):
    return teach(taught, budget_seconds=1.0, seed=3, jobs=1, population=8)


def _program(text_trees: dict):
    return program_from_dict({"format": "brainprog-program", "version": 1, "trees": text_trees}).program


IAP_PROGRAM = {"EVO_O": "Ig", "EVO_C": ["sub", "Iap", "Ib"], "EVO_S": "Ir", "EFI": "CM_C"}


# -- appearance model ------------------------------------------------------------------------


@pytest.mark.parametrize("space", ["hsv", "c1c2c3"])
def test_back_projection_separates_the_swan_from_the_lake(taught, space):
    model = AppearanceModel.fit(taught.images[:4], taught.masks[:4], space=space)
    held_out = model.back_project(taught.images[4])
    mask = taught.masks[4]
    assert held_out.dtype == np.float32 and held_out.shape == mask.shape
    assert held_out[mask].mean() > 0.6 > 0.3 > held_out[~mask].mean()


def test_c1c2c3_bins_pure_colours_and_dark_pixels():
    rgb = np.array([[[255, 0, 0], [0, 255, 0], [10, 10, 10], [200, 100, 100]]], np.uint8)
    index = quantise(rgb, space="c1c2c3", bins=4)
    # Pure red: c1 = arctan(255/1) ≈ π/2 (top bin 3), c2 = c3 = 0: bin (3*4 + 0)*4 + 0.
    assert index[0, 0] == 48 and index[0, 1] == 12
    assert index[0, 2] == 64  # dark pixel: the extra bin
    # c1 = arctan(2) = 1.107 -> bin 2; c2 = c3 = arctan(1/2) = 0.464 -> bin 1.
    assert index[0, 3] == (2 * 4 + 1) * 4 + 1


def test_online_update_follows_papers_000_eq_4(taught):
    model = AppearanceModel.fit(taught.images[:1], taught.masks[:1], space="hsv", bins=8, rate=0.25)
    before = model.copy()
    fresh = AppearanceModel.fit(taught.images[4:5], taught.masks[4:5], space="hsv", bins=8)
    model.update(taught.images[4], taught.masks[4])
    np.testing.assert_allclose(model.object, 0.75 * before.object + 0.25 * fresh.object)
    np.testing.assert_allclose(model.background, 0.75 * before.background + 0.25 * fresh.background)


def test_appearance_file_round_trip(tmp_path, taught):
    model = AppearanceModel.fit(taught.images, taught.masks)
    back = load_appearance(save_appearance(tmp_path / "a.json", model))
    np.testing.assert_allclose(back.back_project(taught.images[0]), model.back_project(taught.images[0]), atol=1e-6)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: "{not json", "not valid JSON"),
        (lambda d: {**d, "format": "brainprog-program"}, "not an appearance model"),
        (lambda d: {**d, "version": 9}, "unsupported appearance model version"),
        (lambda d: {**d, "exec": "rm -rf /"}, "unknown key 'exec'"),
        (lambda d: {**d, "space": "lab"}, "space must be one of"),
        (lambda d: {**d, "object": d["object"][:-1]}, "'object' must be a list of"),
        (lambda d: {**d, "object": [-1.0] + d["object"][1:]}, "negative or non-finite"),
        (lambda d: {**d, "background": [0.0] * len(d["background"])}, "must sum to 1"),
    ],
)
def test_appearance_loader_rejects_bad_files_with_one_line(tmp_path, taught, edit, message):
    document = AppearanceModel.fit(taught.images[:1], taught.masks[:1], bins=4).to_dict()
    changed = edit(document)
    path = tmp_path / "bad.json"
    path.write_text(changed if isinstance(changed, str) else json.dumps(changed))
    with pytest.raises(DataError) as caught:
        load_appearance(path)
    text = str(caught.value)
    assert text.startswith(str(path)) and message in text and "\n" not in text


# -- the Iap terminal ----------------------------------------------------------------------------


def test_iap_is_offered_only_when_taught():
    def reads(programs):
        return any(node.name == "Iap" for p in programs for node in p.tree("EVO_C"))

    rng = np.random.default_rng(0)
    assert not reads(random_program(rng, 1, 4) for _ in range(200))
    assert reads(random_program(rng, 1, 4, offered=APPEARANCE) for _ in range(200))
    plain = random_program(rng, 1, 3)
    assert not reads(mutate_point(plain, rng) for _ in range(200))


def test_iap_program_needs_an_appearance_map(taught):
    program = _program(IAP_PROGRAM)
    assert program.reads_appearance and not _program({**IAP_PROGRAM, "EFI": "CM_I"}).reads_appearance
    with pytest.raises(ProgramError, match="needs a taught appearance model"):
        detect(program, taught.images[0])
    appearance = AppearanceModel.fit(taught.images, taught.masks).back_project(taught.images[0])
    terminals = ImageTerminals(taught.images[0], appearance=appearance)
    assert terminals["Iap"] is not None and np.array_equal(terminals["Iap"], appearance)
    found = detect(program, taught.images[0], appearance=appearance)
    assert np.isfinite(found.saliency).all() and not found.degenerate


def test_exported_iap_program_matches_the_interpreter(tmp_path, taught):
    program = _program(IAP_PROGRAM)
    appearance = AppearanceModel.fit(taught.images, taught.masks).back_project(taught.images[1])
    path = tmp_path / "exported.py"
    path.write_text(program_python(program, StreamParams()))
    spec = importlib.util.spec_from_file_location("exported", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    exported = module.saliency_map(taught.images[1], appearance)
    np.testing.assert_allclose(exported, detect(program, taught.images[1], appearance=appearance).saliency, atol=1e-5)
    with pytest.raises(ValueError, match="reads Iap"):
        module.saliency_map(taught.images[1])
    assert program_from_dict(program_to_dict(program)).program.key() == program.key()


def test_evolution_stops_at_its_deadline_and_keeps_the_warm_start(tmp_path, taught):
    appearance = AppearanceModel.fit(taught.images, taught.masks)
    maps = [appearance.back_project(image) for image in taught.images]
    stack = ImageStack.write(tmp_path, "t", taught.images, taught.masks, appearance=maps)
    seed_program = _program({**IAP_PROGRAM, "EVO_C": "Iap"})
    began = time.perf_counter()
    state = evolve(
        GPConfig(population=6, generations=MAX_GENERATIONS),
        np.random.SeedSequence(1),
        Evaluator(stack, StreamParams()),
        taught=True,
        seeds=(seed_program,),
        deadline=began + 1.0,
    )
    assert state.generation < MAX_GENERATIONS  # the deadline stopped it, not the generation limit
    first = Evaluator(stack, StreamParams()).scores([seed_program])[0].mean()
    assert state.best.fitness >= first > 0.3  # elitism keeps the warm start's F (Iap alone is a good map)


# -- attention -----------------------------------------------------------------------------------


def test_energy_prefers_one_compact_region():
    compact = np.zeros((60, 60), np.float32)
    compact[20:30, 20:30] = 1.0
    spread = np.zeros((60, 60), np.float32)
    spread[::6, ::6] = 1.0
    assert energy(compact) > energy(spread) > 0 and energy(np.zeros((5, 5), np.float32)) == 0.0


def test_combinations_follow_their_formulas(model, taught):
    image = taught.images[2]
    maps = Attention(model, combination=Combination(mode="ensemble")).maps(image)
    fixed = Attention(model, combination=Combination(mode="fixed", k=0.25)).combine(maps)
    np.testing.assert_allclose(fixed, 0.25 * maps["bu"] + 0.75 * maps["td"], atol=1e-6)
    product = Attention(model, combination=Combination(mode="product")).combine(maps)
    np.testing.assert_allclose(product, maps["bu"] * maps["td"], atol=1e-6)
    dynamic = Attention(model, combination=Combination(mode="dynamic", k=0.5, concentration=0.5, alertness=0.2))
    dynamic.combine(maps)
    ratio = energy(maps["bu"]) / energy(maps["td"])
    assert dynamic.k == pytest.approx(min(1.0, max(0.0, 0.5 - 0.5 * 0.5 + 0.2 * ratio)))


def test_gate_keeps_the_search_near_the_prediction(model, swan):
    frame = next(f for f in swan if f.index == 8)
    truth = mask_centroid(frame.truth.mask)
    far = (60.0, 60.0)  # top-left corner: the swan is not there
    for enabled in (True, False):
        attention = Attention(model, combination=Combination(mode="td"), gate=Gate(enabled=enabled, min_side=96))
        attention.start((far[0] - 40, far[1] - 40, 80, 80), (854, 480))
        found = attention.measure(frame.rgb, far)
        if enabled:
            assert found is None or math.dist(found.position, far) < 96
        else:
            assert found is not None and math.dist(found.position, truth) < 40 and attention.searched


def test_taught_tracker_follows_the_swan_and_scores_only_untaught_frames(model, swan):
    # The appearance map alone: this model's programs had one second of evolution.
    tracker = make_tracker("closed", attention=Attention(model, combination=Combination(mode="td")))
    steps = [step for _, step in track(tracker, swan, start_frame=5)]
    assert [s.index for s in steps] == list(range(5, 25))
    frames = {f.index: f for f in swan}
    inside = [bool(frames[s.index].truth.mask[int(round(s.position[1])), int(round(s.position[0]))]) for s in steps]
    assert np.mean(inside) >= 0.9


def test_taught_tracker_with_the_neural_field_follows_the_swan(model, swan):
    """The field filters the combined map on the conspicuity lattice; the swan is still followed."""
    attention = Attention(model, combination=Combination(mode="td"), neural_field=FieldParams(tau=2.0))
    steps = [step for _, step in track(make_tracker("open", attention=attention), swan, start_frame=5)]
    frames = {f.index: f for f in swan}
    inside = [bool(frames[s.index].truth.mask[int(round(s.position[1])), int(round(s.position[0]))]) for s in steps]
    assert len(steps) == 20 and np.mean(inside) >= 0.9


def test_model_file_round_trip_and_bad_files(tmp_path, model, swan):
    path = save_model(tmp_path / "model.json", model)
    back = load_model(tmp_path)
    frame = next(iter(swan))
    a, b = Attention(model), Attention(back)
    assert a.measure(frame.rgb, None).position == pytest.approx(b.measure(frame.rgb, None).position)
    document = json.loads(path.read_text())
    for edit, message in [
        ({"format": "x"}, "not a taught model"),
        ({"programs": {"bu": {"EVO_O": "os.system"}}}, "programs.bu"),
        ({"combination": {"mode": "ensemble", "eval": 1}}, "unknown key 'eval'"),
        ({"resolution": [1, 2]}, "'resolution' must be"),
    ]:
        (tmp_path / "bad.json").write_text(json.dumps({**document, **edit}))
        with pytest.raises(DataError) as caught:
            load_model(tmp_path / "bad.json")
        assert message in str(caught.value) and "\n" not in str(caught.value)


# -- the one honest scorer -------------------------------------------------------------------------


def test_a_lost_frame_scores_as_a_miss(swan):
    frame = next(iter(swan))
    truth = GroundTruth.from_mask(frame.truth.mask)
    centroid = mask_centroid(frame.truth.mask)
    box = truth.box
    shape = frame.truth.mask.shape
    held = score_frame(TrackStep(0, centroid, box, None, False, 0.01, "track"), truth, shape)
    lost = score_frame(TrackStep(1, centroid, box, None, True, 0.01, "lost"), truth, shape)
    assert held.inside and held.centroid_error == pytest.approx(0.0) and held.iou == 1.0
    assert lost.inside is False and lost.iou == 0.0 and lost.centroid_error == pytest.approx(0.0)
    assert lost.otb_center_error == 0.0 and lost.davis_j == 0.0 and lost.davis_f == 0.0
    summary = summarize([held, lost])
    assert summary["inside_rate"] == 0.5 and summary["centroid_precision_20px"] == 0.5
    assert summary["otb_precision_20px"] == 0.5 and summary["otb_success_rate"] == 0.5


def test_start_frame_gives_box_trackers_the_previous_truth(swan):
    steps = [step for _, step in track(make_tracker("kcf"), swan, start_frame=10)]
    assert steps[0].index == 10 and len(steps) == 15


def test_parse_frames():
    assert parse_frames("0-3,7") == (0, 1, 2, 3, 7) and parse_frames("5") == (5,)
    for bad in ("3-1", "a", "1,,2"):
        with pytest.raises(ValueError):
            parse_frames(bad)


# -- the CLI ---------------------------------------------------------------------------------------


def test_teach_then_track_cli(tmp_path, sample_dir, capsys):
    out = tmp_path / "taught"
    video = str(sample_dir / SWAN)
    argv = ["teach", "--video", video, "--frames", "0-9", "--out", str(out), "--budget-seconds", "1"]
    assert main([*argv, "--seed", "5", "--jobs", "1", "--no-references"]) == 0
    for name in ("model.json", "appearance.json", "evolved.txt", "evolved.py", "evolved.json", "bottom_up.json"):
        assert (out / name).is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scored_from_frame"] == 10 and summary["frames"] == 15 and summary["scored_frames"] == 15
    for key in ("inside_rate", "otb_precision_20px", "otb_success_auc", "davis_j", "davis_f", "mean_f", "fps"):
        assert summary[key] is not None
    assert summary["gaze_offset"] is not None and summary["inside_rate_offset"] is not None
    again = tmp_path / "again"
    assert (
        main(
            ["track", "--model", str(out), "--video", video, "--tracker", "open", "--start-frame", "10"]
            + [
                "--out",
                str(again),
            ]
        )
        == 0
    )
    replay = json.loads((again / "summary.json").read_text())
    assert replay["inside_rate"] == summary["inside_rate"]
    assert replay["otb_success_auc"] == summary["otb_success_auc"]
    capsys.readouterr()
    with pytest.raises(SystemExit) as exited:  # argparse rejects the value
        main(["teach", "--video", video, "--frames", "0", "--out", str(tmp_path / "x"), "--bins", "1"])
    assert exited.value.code == 2
    assert main(["teach", "--video", video, "--frames", "30", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "bins must be an integer in [2, 64]" in err and "teaching frame 30 does not exist" in err
    iap = tmp_path / "iap.json"
    iap.write_text(json.dumps({"format": "brainprog-program", "version": 1, "trees": IAP_PROGRAM}))
    assert main(["track", "--program", str(iap), "--video", video, "--tracker", "open"]) == 2
    err = capsys.readouterr().err.strip()
    assert str(iap) in err and "reads Iap" in err and "\n" not in err
    (tmp_path / "broken.json").write_text('{"format": "brainprog-model"}')
    assert main(["track", "--model", str(tmp_path / "broken.json"), "--video", video]) == 2
    err = capsys.readouterr().err.strip()
    assert "broken.json" in err and "unsupported model version" in err and "\n" not in err


def test_a_committees_members_seed_both_taught_evolutions(taught, horse_committee):
    members = warm_start(horse_committee)
    assert [p.key() for p in members] == [m.program.key() for m in load_program_file(horse_committee).members]
    model = teach(taught, generations=1, seed=3, jobs=1, population=8, start=members)
    assert model.meta["warm_start"] == 5
    with tempfile.TemporaryDirectory() as folder:
        stack = ImageStack.write(Path(folder), "t", taught.images, taught.masks)
        best_member = max(float(s.mean()) for s in Evaluator(stack, StreamParams()).scores(list(members)))
    for name in ("bu", "evolved"):  # elitism keeps the best member's F on the teaching frames
        assert model.meta["fitness"][name]["fitness"] >= best_member - 1e-12 > 0.2, name
    with pytest.raises(ValueError, match="9 warm-start programs, more than the population of 8"):
        teach(taught, generations=1, seed=3, jobs=1, population=8, start=members + members[:4])


def test_teach_from_a_committee_and_what_it_refuses(tmp_path, sample_dir, capsys, horse_committee):
    argv = ["teach", "--video", str(sample_dir / SWAN), "--frames", "0-2", "--generations", "1", "--seed", "5"]
    argv += ["--jobs", "1", "--no-references", "--no-video"]
    assert main([*argv, "--from", str(horse_committee), "--out", str(tmp_path / "m")]) == 0
    assert json.loads((tmp_path / "m" / "model.json").read_text())["meta"]["warm_start"] == 5
    committee = load_program_file(horse_committee)
    large = Committee(committee.members * 7, meta=committee.meta)  # 35 members
    save_committee_file(tmp_path / "large.json", large)
    capsys.readouterr()
    assert main([*argv, "--from", str(tmp_path / "large.json"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "large.json: a committee of 35 programs" in err and "population of 30" in err
    assert not (tmp_path / "x").exists()
