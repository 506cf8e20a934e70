"""Committees: the file forms, the whitelist loader, detect / score / show / export, the API, the standalone module."""

import importlib.util
import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

import brainprog
from brainprog import paths
from brainprog.ads import skeleton
from brainprog.ads.saliency import StreamParams
from brainprog.cli import main
from brainprog.datasets.readers import read_rgb
from brainprog.errors import ProgramError
from brainprog.evolution.variation import random_program
from brainprog.programs.committee import Committee, committee_to_dict
from brainprog.programs.export import export_loaded
from brainprog.programs.files import load_program_file, load_single_program, save_committee_file
from brainprog.programs.json_form import LoadedProgram
from brainprog.programs.run import detect

TABLE7 = paths.builtin_program("table7")
OTHER = StreamParams(levels=7, centres=(1, 3), deltas=(2,), cm_level=1, proto_threshold=0.55)


@pytest.fixture(scope="module")
def images(sample_dir):
    folder = sample_dir / "weizmann_horse" / "images"
    return [cv2.resize(read_rgb(p), (64, 48), interpolation=cv2.INTER_AREA) for p in sorted(folder.iterdir())[::6]]


def members(seed=7, n=3):
    """Table 7 and random programs, one with other skeleton parameters (its maps at another size)."""
    rng = np.random.default_rng(seed)
    table7 = load_program_file(TABLE7)
    found = [table7]
    while len(found) < n:
        found.append(LoadedProgram(random_program(rng, 2, 5), OTHER if len(found) == 1 else StreamParams()))
    return found


def committee_file(tmp_path, **options):
    committee = Committee(members(), meta={"resolution": [64, 48]}, **options)
    return save_committee_file(tmp_path / "committee.json", committee), committee


def test_a_committee_round_trips_through_json_and_text(tmp_path, images):
    path, committee = committee_file(tmp_path, rule="rank", weights=(2.0, 1.0, 0.5), proto_threshold=0.4)
    loaded = load_program_file(path)
    assert isinstance(loaded, Committee) and committee_to_dict(loaded) == committee_to_dict(committee)
    text = export_loaded(loaded, "text", tmp_path / "committee.txt", simplify=False)
    again = load_program_file(text)
    assert (again.rule, again.weights, again.proto_threshold, again.meta) == ("rank", (2.0, 1.0, 0.5), 0.4, loaded.meta)
    assert [m.program.key() for m in again.members] == [m.program.key() for m in committee.members]
    assert [m.params for m in again.members] == [m.params for m in committee.members]
    for rgb in images[:2]:
        np.testing.assert_array_equal(again.detect(rgb).saliency, committee.detect(rgb).saliency)


def test_the_combination_is_the_mean_of_the_normalised_maps(images):
    committee = Committee(members())
    rgb = images[0]
    maps = [detect(m.program, rgb, m.params).saliency for m in committee.members]
    assert maps[1].shape != maps[0].shape  # another cm_level: brought to the largest map's size
    shape = max((m.shape for m in maps), key=lambda s: s[0] * s[1])
    expected = np.mean([skeleton.member_map(m, shape) for m in maps], axis=0)
    found = committee.detect(rgb, all_maps=True)
    np.testing.assert_allclose(found.saliency, expected, atol=1e-6)
    assert found.saliency.max() <= 1.0 and sorted(found.conspicuity) == ["m1", "m2", "m3"]
    ranks = skeleton.member_map(maps[0], maps[0].shape, "rank")
    assert ranks.min() == 0.0 and ranks.max() == 1.0
    flat = np.full((6, 8), 0.37, np.float32)
    assert not skeleton.member_map(flat, flat.shape).any()  # a degenerate map abstains


def test_a_committee_of_one_finds_the_programs_proto_object(images):
    table7 = load_program_file(TABLE7)
    alone = Committee([table7])
    same = [
        np.array_equal(alone.detect(rgb).proto_object, detect(table7.program, rgb, table7.params).proto_object)
        for rgb in images
    ]
    assert sum(same) >= len(same) - 1  # the normalisation can move one boundary pixel by rounding


def test_detect_score_and_show_verbs_take_a_committee(tmp_path, sample_dir, capsys):
    path, _ = committee_file(tmp_path)
    horses = sample_dir / "weizmann_horse"
    assert main(["score", "--program", str(path), "--images", str(horses), "--json", str(tmp_path / "s.json")]) == 0
    scored = json.loads((tmp_path / "s.json").read_text())
    assert scored["n"] == 30 and scored["resolution"] == [64, 48] and 0.0 < scored["mean_f"] < 1.0
    api = brainprog.score(horses, program=path)
    assert api["mean_f"] == scored["mean_f"]
    image = horses / "images" / "horse001.jpg"
    assert main(["detect", "--program", str(path), str(image), "--out", str(tmp_path / "det")]) == 0
    assert (tmp_path / "det" / "horse001_m2.png").is_file()
    assert brainprog.detect(image, program=path).proto_object.shape == read_rgb(image).shape[:2]
    capsys.readouterr()
    assert main(["show", str(path)]) == 0
    shown = capsys.readouterr().out
    assert shown.count("MEMBER = ") == 3 and shown.count("EFI   = ") == 3 and "COMMITTEE = " in shown


def test_the_standalone_module_equals_the_interpreter(tmp_path, images):
    for rule in skeleton.COMBINATION_RULES:
        committee = Committee(members(seed=11), rule=rule, weights=(1.0, 3.0, 0.0))
        path = export_loaded(committee, "python", tmp_path / f"{rule}.py")
        spec = importlib.util.spec_from_file_location(rule, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)  # the test runs the exported code; the loader never does
        for rgb in images:
            expected = committee.detect(rgb)
            assert float(np.max(np.abs(module.saliency_map(rgb) - expected.saliency))) <= 1e-5
            np.testing.assert_array_equal(module.proto_object(rgb), expected.proto_object)


def test_the_exported_committee_script_runs_without_brainprog(tmp_path, sample_dir):
    path, committee = committee_file(tmp_path)
    assert main(["export", str(path), "--out", str(tmp_path / "committee.py")]) == 0
    image = sample_dir / "weizmann_horse" / "images" / "horse001.jpg"
    blocked = (
        "import runpy, sys; sys.modules['brainprog'] = sys.modules['primitives'] = None; "
        "sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name='__main__')"
    )
    subprocess.run(
        [sys.executable, "-c", blocked, str(tmp_path / "committee.py"), str(image), str(tmp_path / "out.png")],
        check=True,
        cwd=tmp_path,
        capture_output=True,
    )
    written = cv2.imread(str(tmp_path / "out.png"), cv2.IMREAD_UNCHANGED) == 255
    expected = brainprog.detect(image, program=path).proto_object
    np.testing.assert_array_equal(written, expected)


def _edit(data, case):
    if case == "rule":
        data["rule"] = "median"
    elif case == "weights":
        data["weights"] = [1.0]
    elif case == "zero weights":
        data["weights"] = [0, 0, 0]
    elif case == "member":
        data["members"][1]["trees"]["EFI"] = ["exec", "CM_I"]
    elif case == "no members":
        data["members"] = []
    elif case == "version":
        data["version"] = 9
    elif case == "key":
        data["code"] = "print(1)"
    return data


@pytest.mark.parametrize(
    "case, message",
    [
        ("rule", '"median" is not one of mean, rank'),
        ("weights", "weights must be 3 finite numbers"),
        ("zero weights", "must not all be 0"),
        ("member", 'member 2: EFI: "exec" is not a function of EFI'),
        ("no members", "1 to 64 members"),
        ("version", "newer brainprog"),
        ("key", 'unknown key(s) ["code"]'),
    ],
)
def test_bad_committee_files_are_one_line_and_exit_2(tmp_path, capsys, case, message):
    path, _ = committee_file(tmp_path)
    (tmp_path / "bad.json").write_text(json.dumps(_edit(json.loads(path.read_text()), case)))
    assert main(["show", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.json" in err and message in err, err


def test_bad_committee_text_is_one_line_naming_the_member(tmp_path, capsys):
    path, _ = committee_file(tmp_path)
    text = export_loaded(load_program_file(path), "text", tmp_path / "c.txt").read_text()
    (tmp_path / "bad.txt").write_text(text.replace("MEMBER = 2", "MEMBER = 3"))
    (tmp_path / "bad2.txt").write_text(text.replace("EFI   = ", "EFI   = blur(", 2).replace("blur(", "", 1))
    for name, message in (("bad.txt", "expected MEMBER = 2"), ("bad2.txt", "member 2 (from line")):
        assert main(["score", "--program", str(tmp_path / name), "--images", "."]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and name in err and message in err, err


def test_a_committee_is_refused_where_a_single_program_is_needed(tmp_path):
    path, _ = committee_file(tmp_path)
    with pytest.raises(ProgramError, match="committee of 3 programs, not a single program to seed"):
        load_single_program(path, use="to seed evolution with")


def test_the_benchmarks_greedy_selection_and_combination_are_the_committees(images):
    """benchmarks/committee.py: forward selection with replacement starts from the best member, adds one per
    step, and its weighted mean of member maps is the committee's combination."""
    spec = importlib.util.spec_from_file_location(
        "committee_benchmark", paths.checkout_root() / "benchmarks/committee.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    loaded = members(seed=3)
    truths = [detect(loaded[0].program, rgb, loaded[0].params).proto_object for rgb in images]
    scored = [(rgb, truth) for rgb, truth in zip(images, truths)]  # member 1's own proto-objects as the truth
    maps = np.stack([bench._member_maps(m, scored, "mean") for m in loaded[::2]])  # members 1 and 3 (one size)
    steps = bench._greedy(maps, scored, 0.3, 3)
    assert steps[0] == [1, 0] and [sum(c) for c in steps] == [1, 2, 3]
    committee = Committee(loaded[::2], weights=(2.0, 1.0))
    combined = bench._combined(maps, [2, 1])
    for index, rgb in enumerate(images[:2]):
        np.testing.assert_allclose(combined[index], committee.detect(rgb).saliency, atol=1e-6)
