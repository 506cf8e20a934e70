"""Hardening catalogue, families 3 to 6: silent wrong numbers, unbounded work, tracebacks, small ones.

Every case runs the real CLI on real files; the expected outcome is exit 2 with one line naming
the file and the problem, or (where the user asked for it) the item skipped and recorded.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import zlib

import cv2
import numpy as np
import pytest

from brainprog import paths
from brainprog.datasets.readers import SkippedItemWarning

TABLE7 = paths.sample_dir() / "table7_dinosaur.json"
SWAN = paths.sample_dir() / "davis2016-blackswan"


def _png_header_only(path, width, height):
    """A PNG whose header claims ``width`` x ``height`` (a bomb needs no pixels to be refused)."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk)))


def _program(tmp_path, **meta):
    data = json.loads(TABLE7.read_text())
    data["meta"].update(meta)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    return path


# -- family 3: silent wrong numbers ------------------------------------------------------------


@pytest.mark.parametrize(
    "resolution",
    [[1.9, 2.9], "160x120", [160], [160, 120, 3], [0, 0], [100000, 100000], [True, 120]],
    ids=["floats", "string", "one", "three", "zero", "huge", "bool"],
)
def test_a_program_meta_resolution_is_validated(tmp_path, resolution, run_cli, expect_one_line):
    path = _program(tmp_path, resolution=resolution)
    expect_one_line(run_cli("show", path), str(path), "resolution must be [width, height]")


def test_masks_of_a_frame_folder_pair_by_name(tmp_path, run_cli, expect_one_line):
    frames, masks = tmp_path / "frames_only", tmp_path / "masks"
    shutil.copytree(SWAN / "frames", frames)
    shutil.copytree(SWAN / "masks", masks)
    (masks / "00003.png").unlink()
    line = expect_one_line(run_cli("track", "--video", frames, "--masks", masks, "--out", tmp_path / "t"))
    assert "00003.jpg" in line and "no mask with stem '00003'" in line


def test_resume_after_the_images_changed_is_refused(tmp_path, run_cli, expect_one_line, small_set, tiny_config):
    data = small_set(tmp_path / "set")
    config = tiny_config(tmp_path / "tiny.toml", data)
    out = tmp_path / "out"
    assert run_cli("evolve", config, "--out", out, "--quiet")[0] == 0
    recorded = json.loads((out / "experiment.json").read_text())["data"]
    assert recorded["items"] == 9 and len(recorded["fingerprint"]) == 64
    image = data / "images" / "horse001.jpg"
    cv2.imwrite(str(image), cv2.flip(cv2.imread(str(image)), 1))  # same name and size, other pixels
    expect_one_line(run_cli("evolve", config, "--out", out, "--resume", "--quiet"), "data in", "changed")


def test_an_empty_config_is_refused(tmp_path, run_cli, expect_one_line):
    config = tmp_path / "empty.toml"
    config.write_text("")
    expect_one_line(run_cli("evolve", config, "--out", tmp_path / "o"), "data.path is not set")


@pytest.mark.parametrize("shape", [(1, 1), (48, 64)], ids=["1x1", "constant-64x48"])
@pytest.mark.parametrize("program", ["itti", "table7"])
def test_a_degenerate_map_scores_zero(tmp_path, shape, program, run_cli):
    (tmp_path / "set" / "images").mkdir(parents=True)
    (tmp_path / "set" / "masks").mkdir()
    cv2.imwrite(str(tmp_path / "set" / "images" / "a.png"), np.full((*shape, 3), 100, np.uint8))
    mask = np.zeros(shape, np.uint8)
    mask[: max(1, shape[0] // 2), : max(1, shape[1] // 2)] = 255
    cv2.imwrite(str(tmp_path / "set" / "masks" / "a.png"), mask)
    code, _ = run_cli("score", "--program", program, "--images", tmp_path / "set", "--json", tmp_path / "s.json")
    assert code == 0 and json.loads((tmp_path / "s.json").read_text())["mean_f"] == 0.0


def test_skipped_items_are_recorded_and_kept_out_of_the_folds(tmp_path, run_cli, small_set, tiny_config):
    data = small_set(tmp_path / "set")
    (data / "images" / "horse034.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    config = tiny_config(tmp_path / "tiny.toml", data)
    out = tmp_path / "out"
    with pytest.warns(SkippedItemWarning, match="horse034.jpg"):
        assert run_cli("evolve", config, "--out", out, "--quiet", "--skip-bad")[0] == 0
    skipped = json.loads((out / "experiment.json").read_text())["data"]["skipped"]
    assert [s["path"] for s in skipped] == [str(data / "images" / "horse034.jpg")] and skipped[0]["reason"]
    assert "horse034" not in (out / "folds.csv").read_text()


def test_detect_that_writes_nothing_does_not_claim_success(tmp_path, run_cli, expect_one_line):
    out = tmp_path / "maps"
    (out / "horse001_saliency.png").mkdir(parents=True)  # an output that cannot be written
    horse = paths.sample_dir() / "weizmann_horse" / "images" / "horse001.jpg"
    expect_one_line(run_cli("detect", "--program", "itti", horse, "--out", out), "could not be written")


# -- family 4: unbounded work -----------------------------------------------------------------


@pytest.mark.parametrize("verb", ["show", "evolve"])
@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "folder"])
def test_special_files_are_refused_without_reading(tmp_path, verb, kind, run_cli, expect_one_line):
    suffix = ".json" if verb == "show" else ".toml"
    if kind == "fifo":
        path = tmp_path / f"pipe{suffix}"
        os.mkfifo(path)
    elif kind == "folder":
        path = tmp_path / f"dir{suffix}"
        path.mkdir()
    else:
        path = "/dev/zero"
    if verb == "evolve" and kind == "dev-zero":
        pytest.skip("a config must end in .toml or .yaml, which /dev/zero does not")
    expect_one_line(run_cli(verb, path), str(path), "a regular file" if kind != "folder" else "folder")


def test_a_50_mb_program_file_is_refused(tmp_path, run_cli, expect_one_line):
    path = tmp_path / "big.json"
    with open(path, "wb") as handle:
        handle.truncate(50 * 2**20)
    expect_one_line(run_cli("show", path), str(path), "larger than")


def test_a_10000_deep_program_is_refused(tmp_path, run_cli, expect_one_line):
    text = TABLE7.read_text()
    start = text.index('"EVO_O": ') + len('"EVO_O": ')
    end = text.index("\n", start)
    path = tmp_path / "deep.json"
    path.write_text(text[:start] + '["sqrt", ' * 10000 + '"Ir"' + "]" * 10000 + text[end:].lstrip("]").lstrip())
    expect_one_line(run_cli("show", path), str(path), "nested")


@pytest.mark.parametrize("skip", [False, True], ids=["raise", "skip"])
@pytest.mark.parametrize("size", [(100000, 100000), (20000, 20000), (17000, 8)], ids=["100k", "20k", "wide"])
def test_a_huge_image_is_refused_from_its_header(tmp_path, size, skip, run_cli, expect_one_line, small_set):
    data = small_set(tmp_path / "set", stems=("horse001", "horse011"))
    _png_header_only(data / "masks" / "horse011.png", *size)
    argv = ["score", "--program", "itti", "--images", data, "--json", tmp_path / "s.json"]
    if skip:
        with pytest.warns(SkippedItemWarning, match="horse011.png"):
            code, _ = run_cli(*argv, "--skip-bad")
        assert code == 0 and json.loads((tmp_path / "s.json").read_text())["skipped"] == 1
    else:
        code, lines = run_cli(*argv)
        expect_one_line((code, lines), "horse011.png", f"image is {size[0]}x{size[1]}, beyond the limits")


def test_a_small_png_that_decodes_huge_is_refused(tmp_path, run_cli, expect_one_line, small_set):
    data = small_set(tmp_path / "set", stems=("horse001",))
    ok, png = cv2.imencode(".png", np.zeros((9000, 9000), np.uint8))
    assert ok and len(png) < 1_000_000
    (data / "masks" / "horse001.png").write_bytes(png.tobytes())
    expect_one_line(run_cli("score", "--images", data), "horse001.png", "9000x9000, beyond the limits")


def test_a_huge_resolution_is_refused_by_the_option(run_cli, expect_one_line):
    expect_one_line(run_cli("score", "--images", "x", "--resolution", "100000x100000"), "--resolution")


@pytest.mark.parametrize(
    ("section", "line", "needle"),
    [
        ("gp", "population = 1000000000000000000000000000000", "gp.population must be <="),
        ("gp", "tournament = 1000000000000", "gp.tournament must be <="),
        ("gp", "generations = 10000000", "gp.generations must be <="),
        ("gp", "init_max_depth = 30\ndynamic_max_depth = 30\nmax_depth = 30", "gp.init_max_depth must be <="),
        ("data", "resolution = [100000, 100000]", "data.resolution must be"),
        ("data", "folds = 1000000", "data.folds must be <="),
        ("protocol", "runs_per_fold = 100000000", "protocol.runs_per_fold must be <="),
        ("top", "cache_mb = 10000000000", "cache_mb must be <="),
        ("ads", "levels = 1000", "ads.levels must be <="),
        ("top", "seed = " + "9" * 5000, "malformed config"),
    ],
    ids=[
        "population",
        "tournament",
        "generations",
        "depth",
        "resolution",
        "folds",
        "runs",
        "cache",
        "levels",
        "5000-digits",
    ],
)
def test_every_size_in_a_config_has_a_limit_checked_before_work(
    tmp_path, section, line, needle, run_cli, expect_one_line, tiny_config
):
    config = tiny_config(tmp_path / "c.toml", tmp_path / "set")
    text = config.read_text()
    for key in re.findall(r"^(\w+) =", line, re.M):
        text = re.sub(rf"^{key} = .*\n", "", text, flags=re.M)
    if section == "ads":
        text += f"\n[ads]\n{line}\n"
    elif section == "top":
        text = f"{line}\n{text}"
    else:
        text = text.replace(f"[{section}]\n", f"[{section}]\n{line}\n")
    config.write_text(text)
    expect_one_line(run_cli("evolve", config, "--out", tmp_path / "o"), str(config), needle)
    assert not (tmp_path / "o").exists()


# -- family 5: one line where a traceback was ------------------------------------------------


@pytest.fixture(scope="module")
def finished(tmp_path_factory, small_set, tiny_config):
    """A finished tiny experiment, copied by each test that damages it."""
    root = tmp_path_factory.mktemp("finished")
    config = tiny_config(root / "tiny.toml", small_set(root / "set"))
    from brainprog.cli.main import main

    assert main(["evolve", str(config), "--out", str(root / "out"), "--quiet"]) == 0
    return root


@pytest.mark.parametrize(
    ("relative", "damage"),
    [
        ("fold0/run0/checkpoint.json", "truncate"),
        ("fold0/run0/checkpoint.json", "empty"),
        ("experiment.json", "truncate"),
        ("experiment.json", "empty"),
        ("fold0/run0/summary.json", "truncate"),
        ("fold0/run0/summary.json", "empty"),
        ("stacks/fold0_train_images.npy", "truncate"),
    ],
    ids=[
        "checkpoint-cut",
        "checkpoint-empty",
        "experiment-cut",
        "experiment-empty",
        "summary-cut",
        "summary-empty",
        "stack-cut",
    ],
)
def test_a_damaged_results_file_on_resume_is_one_line(finished, tmp_path, relative, damage, run_cli, expect_one_line):
    out = tmp_path / "out"
    shutil.copytree(finished / "out", out)
    if relative.endswith("checkpoint.json"):
        (out / "fold0" / "run0" / "summary.json").unlink()  # so that the run resumes from its checkpoint
    target = out / relative
    data = target.read_bytes()
    target.write_bytes(b"" if damage == "empty" else data[: len(data) // 2])
    line = expect_one_line(run_cli("evolve", finished / "tiny.toml", "--out", out, "--resume", "--quiet"))
    assert str(target) in line and ("unreadable" in line)
    assert not (out / ".lock").exists()


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"frame,x,y,w,h\n0,1,2,3,\xff\xfe\n", "not UTF-8"),
        (b"frame,x,y,w,h\n0,1e300,2,30,40\n", "beyond"),
        (b"frame,x,y,w,h\n" + b"9" * 5000 + b",1,2,30,40\n", "expected 'frame,x,y,w,h'"),
        (b"frame,x,y,w,h\n0,1,2,3\n", "expected 'frame,x,y,w,h'"),
    ],
    ids=["non-utf8", "1e300", "5000-digits", "short-row"],
)
def test_a_bad_box_file_is_one_line(tmp_path, content, needle, run_cli, expect_one_line):
    boxes = tmp_path / "boxes.csv"
    boxes.write_bytes(content)
    frames = tmp_path / "frames_only"
    shutil.copytree(SWAN / "frames", frames)
    argv = ["track", "--video", frames, "--boxes", boxes, "--tracker", "kcf", "--out", tmp_path / "t"]
    expect_one_line(run_cli(*argv), str(boxes), needle)


@pytest.mark.parametrize("seed", ["-1", "1e3", "9" * 5000], ids=["negative", "float", "5000-digits"])
def test_a_bad_seed_option_is_one_line(seed, run_cli, expect_one_line):
    expect_one_line(run_cli("evolve", "c.toml", "--seed", seed), "--seed")


def test_a_negative_seed_in_a_config_is_one_line(tmp_path, run_cli, expect_one_line, tiny_config):
    config = tiny_config(tmp_path / "c.toml", tmp_path / "set")
    config.write_text(config.read_text().replace("seed = 1", "seed = -5"))
    expect_one_line(run_cli("evolve", config), str(config), "seed must be >= 0")


# -- family 6: smaller ones ---------------------------------------------------------------------


def test_duplicate_yaml_keys_are_refused(tmp_path, run_cli, expect_one_line):
    config = tmp_path / "c.yaml"
    config.write_text("name: a\ngp:\n  population: 6\n  population: 8\n")
    expect_one_line(run_cli("evolve", config), str(config), "duplicate key 'population'")


def test_a_jpeg_with_trailing_bytes_is_read(tmp_path, run_cli, small_set):
    data = small_set(tmp_path / "set", stems=("horse001", "horse011"))
    jpeg = data / "images" / "horse001.jpg"
    jpeg.write_bytes(jpeg.read_bytes() + b"\0" * 10_000)
    code, _ = run_cli("score", "--images", data, "--json", tmp_path / "s.json")
    assert code == 0 and json.loads((tmp_path / "s.json").read_text())["n"] == 2


def test_a_truncated_jpeg_is_still_refused(tmp_path, run_cli, expect_one_line, small_set):
    data = small_set(tmp_path / "set", stems=("horse001",))
    jpeg = data / "images" / "horse001.jpg"
    jpeg.write_bytes(jpeg.read_bytes()[:-2000])
    expect_one_line(run_cli("score", "--images", data), "horse001.jpg", "truncated")


def test_too_many_folds_names_the_folder_and_the_key(tmp_path, run_cli, expect_one_line, small_set, tiny_config):
    data = small_set(tmp_path / "set", stems=("horse001", "horse011", "horse023"))
    config = tiny_config(tmp_path / "c.toml", data)
    config.write_text(config.read_text().replace("folds = 3", "folds = 10"))
    out = tmp_path / "o"
    expect_one_line(run_cli("evolve", config, "--out", out), str(data), "data.folds = 10", "from 3 items")
    assert not out.exists()


def test_a_bad_split_file_leaves_no_folder_and_keeps_one_that_was_there(
    tmp_path, run_cli, expect_one_line, small_set, tiny_config
):
    split = tmp_path / "split.csv"
    split.write_text("image,fold\nhorse001,0\n")
    config = tiny_config(tmp_path / "c.toml", small_set(tmp_path / "set"))
    config.write_text(config.read_text().replace("folds = 3", f'folds = 3\nfolds_file = "{split}"'))
    made, kept = tmp_path / "made", tmp_path / "kept"
    expect_one_line(run_cli("evolve", config, "--out", made), str(split), "expected the header group,fold")
    assert not made.exists()
    kept.mkdir()
    expect_one_line(run_cli("evolve", config, "--out", kept), str(split), "expected the header group,fold")
    assert kept.is_dir() and not any(kept.iterdir())


def test_a_bad_test_fold_is_refused_before_anything_is_written(
    tmp_path, run_cli, expect_one_line, small_set, tiny_config
):
    config = tiny_config(tmp_path / "c.toml", small_set(tmp_path / "set"))
    config.write_text(config.read_text().replace("test_folds = [0]", "test_folds = [5]"))
    out = tmp_path / "o"
    expect_one_line(run_cli("evolve", config, "--out", out), str(config), "fold 5 does not exist")
    assert not out.exists()


def test_a_lock_of_a_live_but_unrelated_pid_is_stale(finished, tmp_path, run_cli):
    out = tmp_path / "out"
    shutil.copytree(finished / "out", out)
    (out / ".lock").write_text("1")  # init: alive, and no brainprog
    code, lines = run_cli("evolve", finished / "tiny.toml", "--out", out, "--resume", "--quiet")
    assert code == 0, lines
    assert not (out / ".lock").exists()


def test_sigterm_ends_an_evolution_in_one_line_and_releases_the_lock(tmp_path, small_set, tiny_config):
    import signal
    import subprocess
    import sys
    import time

    config = tiny_config(tmp_path / "c.toml", small_set(tmp_path / "set"), gp="")
    config.write_text(config.read_text().replace("generations = 1", "generations = 200"))
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--quiet"]
    process = subprocess.Popen(argv, stderr=subprocess.PIPE, text=True)
    checkpoint = out / "fold0" / "run0" / "checkpoint.json"
    deadline = time.time() + 60
    while not checkpoint.exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert err.strip().splitlines() == ["brainprog: terminated (SIGTERM); an evolution continues with --resume"]
    assert checkpoint.exists() and not (out / ".lock").exists()


@pytest.mark.parametrize(
    ("text", "only", "needle"),
    [
        ("", None, "images.results is not set"),
        ('[images]\nresults = "r"\n', None, "images.path is not set"),
        ("", "trackers", "trackers.videos is not set"),
        ('[trackers]\nvideos = "v"\n', "images", "images.results is not set"),
    ],
    ids=["empty", "no-images-path", "only-trackers", "only-images"],
)
def test_a_compare_config_without_a_needed_key_names_the_file(
    expect_one_line, run_cli, tmp_path, monkeypatch, text, only, needle
):
    config = tmp_path / "compare.toml"
    config.write_text(text)
    monkeypatch.chdir(tmp_path)
    argv = ["compare", config, "--out", tmp_path / "o", *(["--only", only] if only else [])]
    expect_one_line(run_cli(*argv), f"{config}: {needle}")
    assert not (tmp_path / "o").exists()
