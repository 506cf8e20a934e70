"""The detect and score verbs on real images; bad input is one line and exit code 2."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import brainprog
from brainprog.cli import main
from brainprog.paths import builtin_program

TABLE7 = str(builtin_program("table7"))


def test_score_itti_writes_the_json_keys(sample_dir, tmp_path, capsys):
    out = tmp_path / "itti.json"
    assert main(["score", "--program", "itti", "--images", str(sample_dir / "weizmann_horse"), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["n"] == 30 and 0.0 < result["mean_f"] < 1.0
    assert {"mean_precision", "mean_recall"} <= set(result)
    assert "mean (n=30)" in capsys.readouterr().out


def test_score_with_a_program_file_differs_from_itti(sample_dir, tmp_path):
    images = str(sample_dir / "weizmann_horse")
    main(["score", "--program", "itti", "--images", images, "--json", str(tmp_path / "a.json")])
    main(["score", "--program", TABLE7, "--images", images, "--json", str(tmp_path / "b.json")])
    a, b = (json.loads((tmp_path / n).read_text()) for n in ("a.json", "b.json"))
    assert a["n"] == b["n"] and a["mean_f"] != b["mean_f"]


def test_detect_writes_maps_and_overlay(sample_dir, tmp_path):
    image = sorted((sample_dir / "weizmann_horse" / "images").iterdir())[0]
    assert main(["detect", "--program", TABLE7, str(image), "--out", str(tmp_path)]) == 0
    shape = cv2.imread(str(image)).shape[:2]
    for suffix in ("saliency", "proto", "CM_I", "CM_O", "CM_C", "CM_S"):
        written = cv2.imread(str(tmp_path / f"{image.stem}_{suffix}.png"))
        assert written is not None and written.shape[:2] == shape, suffix
    overlay = cv2.imread(str(tmp_path / f"{image.stem}_overlay.png"))
    assert overlay.shape[1] == shape[1] and overlay.shape[0] > shape[0]  # a legend band under the image


def test_detect_on_an_image_set_draws_the_truth_and_gives_f(sample_dir, tmp_path):
    images = sample_dir / "weizmann_horse"
    report = tmp_path / "detect.json"
    assert main(["detect", "--program", TABLE7, str(images), "--out", str(tmp_path), "--json", str(report)]) == 0
    rows = json.loads(report.read_text())["images"]
    assert len(rows) == len(list((images / "images").iterdir()))
    scored = tmp_path / "score.json"
    assert main(["score", "--program", TABLE7, "--images", str(images), "--json", str(scored)]) == 0
    expected = {Path(row["image"]).stem: row["f"] for row in json.loads(scored.read_text())["images"]}
    assert all(row["mask"].endswith(".png") and row["f"] == expected[Path(row["image"]).stem] for row in rows)
    overlay = cv2.imread(str(tmp_path / f"{Path(rows[0]['image']).stem}_overlay.png"))
    assert (overlay[..., 1] == 200).any()  # the green ground-truth outline (BGR 0, 200, 0)


def _bad_set(tmp_path, mask):
    (tmp_path / "images").mkdir()
    (tmp_path / "masks").mkdir()
    cv2.imwrite(str(tmp_path / "images" / "a.png"), np.full((20, 30, 3), 90, np.uint8))
    cv2.imwrite(str(tmp_path / "masks" / "a.png"), mask)
    return tmp_path


def test_score_with_an_empty_mask_fails_in_one_line(tmp_path, capsys):
    images = _bad_set(tmp_path, np.zeros((20, 30), np.uint8))
    assert main(["score", "--images", str(images)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "a.png" in err and "empty" in err


def test_score_with_a_wrong_size_mask_fails_in_one_line(tmp_path, capsys):
    images = _bad_set(tmp_path, np.full((10, 30), 255, np.uint8))
    assert main(["score", "--images", str(images)]) == 2
    assert "mask is 30x10 but image is 30x20" in capsys.readouterr().err


def test_detect_with_a_missing_file(tmp_path, capsys):
    assert main(["detect", str(tmp_path / "none.jpg"), "--out", str(tmp_path)]) == 2
    assert "none.jpg: no such file" in capsys.readouterr().err


def test_a_program_runs_at_its_recorded_resolution_by_default(tmp_path):
    from brainprog.programs.files import load_program_file, save_program_file
    from brainprog.tracking.detectors import resolve_detector

    loaded = load_program_file(TABLE7)
    path = save_program_file(tmp_path / "p.json", loaded.program, meta={"resolution": [64, 48]})
    assert resolve_detector(str(path)).resolution == (64, 48)
    assert resolve_detector(str(path), resolution=None).resolution is None
    assert resolve_detector(TABLE7).resolution is None


def test_text_and_json_forms_of_a_program_score_the_same(tmp_path, sample_dir):
    from brainprog.programs.export import write_all_forms
    from brainprog.programs.files import load_program_file

    loaded = load_program_file(TABLE7)
    write_all_forms(tmp_path / "best", loaded.program, loaded.params, {"resolution": [64, 48]})
    assert load_program_file(tmp_path / "best.txt").meta["resolution"] == [64, 48]
    images = str(sample_dir / "weizmann_horse")
    for form in ("json", "txt"):
        main(
            [
                "score",
                "--program",
                str(tmp_path / f"best.{form}"),
                "--images",
                images,
                "--json",
                str(tmp_path / f"{form}.scores"),
            ]
        )
    scores = [json.loads((tmp_path / f"{form}.scores").read_text())["mean_f"] for form in ("json", "txt")]
    assert scores[0] == scores[1]


def test_version_and_help_import_no_heavy_library():
    """``brainprog --help`` builds every verb's parser without NumPy, OpenCV or matplotlib."""
    code = (
        "import sys; from brainprog.cli.main import build_parser; build_parser().format_help(); "
        "print(sorted(m for m in ('numpy', 'cv2', 'matplotlib', 'pandas', 'deap') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
    version = subprocess.run([sys.executable, "-m", "brainprog", "--version"], capture_output=True, text=True)
    assert version.returncode == 0 and version.stdout.strip() == f"brainprog {brainprog.__version__}"


def test_json_to_standard_output_is_the_only_thing_there(sample_dir, capsys):
    assert main(["score", "--program", "table7", "--images", str(sample_dir / "weizmann_horse"), "--json", "-"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["n"] == 30 and result["program"] == "table7" and "mean (n=30)" in captured.err


def test_a_closed_pipe_ends_quietly(sample_dir):
    """``brainprog show ... | head -1``: exit 0, nothing on standard error."""
    show = subprocess.Popen(
        [sys.executable, "-m", "brainprog", "show", "table7"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    show.stdout.readline()
    show.stdout.close()
    _, err = show.communicate()
    assert show.returncode == 0 and err == b""


def test_itti_is_accepted_by_show_and_export(tmp_path, capsys):
    assert main(["show", "itti"]) == 0
    assert "Gabor" in capsys.readouterr().out
    assert main(["export", "itti", "--out", str(tmp_path / "itti.txt")]) == 0
    assert "EFI   = (N(CM_I) + N(CM_O) + N(CM_C)) / 3" in (tmp_path / "itti.txt").read_text()
    assert main(["export", "itti", "--out", str(tmp_path / "itti.py")]) == 2
    assert "text form only" in capsys.readouterr().err


def test_every_argument_of_every_verb_has_help():
    from brainprog.cli.main import build_parser

    parser = build_parser()
    verbs = next(a for a in parser._actions if a.dest == "command").choices
    missing = [
        f"{verb} {action.dest}"
        for verb, sub in verbs.items()
        for action in sub._actions
        if action.dest != "help" and not action.help
    ]
    assert missing == []


def test_the_teach_verb_constants_kept_light_agree_with_the_library():
    from brainprog.cli import teach
    from brainprog.protocol import teaching
    from brainprog.tracking import appearance

    assert teach.DEFAULT_BUDGET == teaching.DEFAULT_BUDGET and teach.MAX_BINS == appearance.MAX_BINS
    assert (
        set(teach.COLOUR_SPACES) == set(appearance.COLOUR_SPACES) and teach.COLOUR_SPACES[0] == teaching.DEFAULT_SPACE
    )


def test_a_text_form_export_must_end_in_txt_and_teaching_frames_must_exist(sample_dir, tmp_path, capsys):
    assert main(["export", "table7", "--out", str(tmp_path / "p.text"), "--format", "text"]) == 2
    assert "must end in .txt" in capsys.readouterr().err and not (tmp_path / "p.text").exists()
    video = str(sample_dir / "davis2016-blackswan")
    assert main(["teach", "--video", video, "--frames", "30-40", "--out", str(tmp_path / "t")]) == 2
    assert "teaching frame 40 does not exist (the sequence has 25 frames, 0-24)" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["teach", "--video", "v", "--frames", "0", "--out", "o", "--budget-seconds", "0"],
        ["teach", "--video", "v", "--frames", "0", "--out", "o", "--budget-seconds", "nan"],
        ["pick", "results", "--fps", "-3"],
        ["pick", "results", "--fps", "many"],
    ],
)
def test_a_budget_or_frame_rate_that_is_not_a_positive_number_is_refused(argv, tmp_path, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    assert f"expected a positive number, got {argv[-1]!r}" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
