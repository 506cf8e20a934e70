"""Hardening catalogue: on a damaged image or video, standard error holds brainprog's one line only.

libpng and FFmpeg print their own line on a bad file from C, past Python's ``sys.stderr``; so
every case runs the CLI in a subprocess and counts the lines of its real standard error.
"""

from __future__ import annotations

import os
import subprocess
import sys

import cv2
import pytest

from brainprog import paths

SWAN = paths.sample_dir() / "davis2016-blackswan"
HORSE = paths.sample_dir() / "weizmann_horse"


def _stderr(*argv) -> list[str]:
    """The lines of standard error of ``brainprog ARGV`` run in a subprocess, which must exit 2."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    process = subprocess.run(
        [sys.executable, "-m", "brainprog", *map(str, argv)], capture_output=True, text=True, env=env, timeout=600
    )
    assert process.returncode == 2, process.stderr
    return process.stderr.splitlines()


def _one_line(lines, path, needle):
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"brainprog: error: {path}: ") and needle in lines[0], lines


@pytest.fixture(scope="module")
def video(tmp_path_factory) -> bytes:
    """The swan as an MPEG-4 file, its bytes."""
    path = tmp_path_factory.mktemp("video") / "swan.mp4"
    frames = sorted((SWAN / "frames").iterdir())
    height, width = cv2.imread(str(frames[0])).shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (width, height))
    for frame in frames:
        writer.write(cv2.imread(str(frame)))
    writer.release()
    return path.read_bytes()


@pytest.mark.parametrize("keep", [60, 100, 200, -20, -5], ids=["header", "in-ihdr", "in-idat", "no-iend", "cut-iend"])
@pytest.mark.parametrize("which", ["mask", "image"])
def test_a_truncated_png_is_one_line(small_set, tmp_path, keep, which):
    data = small_set(tmp_path / "set", stems=("horse001", "horse011"))
    if which == "image":
        image = cv2.imread(str(data / "images" / "horse011.jpg"))
        (data / "images" / "horse011.jpg").unlink()
        target = data / "images" / "horse011.png"
        cv2.imwrite(str(target), image)
    else:
        target = data / "masks" / "horse011.png"
    whole = target.read_bytes()
    target.write_bytes(whole[:keep])
    _one_line(_stderr("score", "--images", data), target, "")


def test_an_evolution_on_a_truncated_png_is_one_line(small_set, tiny_config, tmp_path):
    data = small_set(tmp_path / "set")
    mask = data / "masks" / "horse034.png"
    mask.write_bytes(mask.read_bytes()[:200])
    config = tiny_config(tmp_path / "tiny.toml", data)
    _one_line(_stderr("evolve", config, "--out", tmp_path / "o", "--quiet"), mask, "cannot decode image")


def test_detect_on_a_truncated_png_is_one_line(tmp_path):
    image = tmp_path / "horse.png"
    cv2.imwrite(str(image), cv2.imread(str(HORSE / "images" / "horse001.jpg")))
    image.write_bytes(image.read_bytes()[:300])
    _one_line(_stderr("detect", "--program", "itti", image, "--out", tmp_path / "o"), image, "cannot decode image")


def _damaged(data: bytes, how: str) -> bytes:
    if how == "text":
        return b"this is a text file, not a video\n"
    if how == "empty":
        return b""
    if how == "half":
        return data[: len(data) // 2]
    if how == "header-only":
        return data[:64]
    middle = bytearray(data)
    middle[len(data) // 5 : len(data) // 3] = os.urandom(len(data) // 3 - len(data) // 5)
    return bytes(middle)


@pytest.mark.parametrize("how", ["text", "empty", "half", "header-only", "noise-in-the-middle"])
@pytest.mark.parametrize("suffix", [".mp4", ".avi"])
def test_a_damaged_video_file_is_one_line(tmp_path, video, how, suffix):
    path = tmp_path / f"swan{suffix}"
    path.write_bytes(_damaged(video, how))
    lines = _stderr("track", "--video", path, "--masks", SWAN / "masks", "--tracker", "kcf", "--out", tmp_path / "o")
    _one_line(lines, path, "")
