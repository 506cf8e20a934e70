"""``brainprog track --source``: a tracker on a live stream, tested without a camera.

A video file made from the sample swan is played in real time (at its own frame rate), so frames
arrive as a camera's would and some may be dropped on a loaded machine: the assertions hold for any
load (the counts add up, every line parses, times are positive). A stall is made for real: an MJPEG
stream over HTTP that stops sending; Ctrl-C is a real SIGINT to a subprocess.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import pytest

import brainprog
from brainprog import paths
from brainprog.cli.main import main
from brainprog.programs.committee import Committee

SWAN = paths.sample_dir() / "davis2016-blackswan"
JPEGS = sorted((SWAN / "frames").glob("*.jpg"))
KEYS = {"frame", "captured", "latency_ms", "step_ms", "point", "box", "lost", "dropped"}


def _video(path, fps: float):
    first = cv2.imread(str(JPEGS[0]))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (first.shape[1], first.shape[0]))
    for jpeg in JPEGS:
        writer.write(cv2.imread(str(jpeg)))
    writer.release()
    return path


@pytest.fixture(scope="module")
def swan_video(tmp_path_factory):
    """The sample swan's 25 frames as an MJPEG AVI at 30 fps (0.83 s in real time)."""
    return _video(tmp_path_factory.mktemp("live") / "swan.avi", 30)


@pytest.fixture(scope="module")
def slow_video(tmp_path_factory):
    """The same frames at 5 fps (5 s in real time): a run ended early ends long before the video does."""
    return _video(tmp_path_factory.mktemp("live") / "slow.avi", 5)


@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    """A model taught in one generation on the swan's first frames."""
    out = tmp_path_factory.mktemp("taught") / "m"
    argv = ["teach", "--video", str(SWAN), "--frames", "0-2", "--out", str(out), "--generations", "1"]
    assert main([*argv, "--seed", "5", "--jobs", "1", "--no-references", "--no-video"]) == 0
    return out


def _live(capsys, tmp_path, *argv) -> tuple[list[dict], dict]:
    """Run ``brainprog track ARGV --json FILE`` in this process: its JSON lines and its summary."""
    summary = tmp_path / "summary.json"
    capsys.readouterr()
    assert main(["track", *map(str, argv), "--json", str(summary)]) == 0
    out, err = capsys.readouterr()
    assert "ended:" in err.strip().splitlines()[-1]
    return [json.loads(line) for line in out.splitlines()], json.loads(summary.read_text())


def _check_counts(lines: list[dict], summary: dict) -> None:
    assert all(set(line) == KEYS for line in lines)
    assert len(lines) == summary["processed"] >= 1
    assert summary["read"] == summary["processed"] + summary["dropped"]
    indices = [line["frame"] for line in lines]
    assert indices == sorted(set(indices)) and indices[-1] < summary["read"]
    assert all(line["latency_ms"] >= line["step_ms"] > 0 for line in lines)
    assert all(later["captured"] > earlier["captured"] for earlier, later in zip(lines, lines[1:]))
    dropped = [line["dropped"] for line in lines]
    assert dropped == sorted(dropped) and 0 <= dropped[-1] <= summary["dropped"]


def test_a_taught_model_follows_a_video_played_in_real_time(capsys, tmp_path, swan_video, taught):
    lines, summary = _live(capsys, tmp_path, "--model", taught, "--source", swan_video)
    _check_counts(lines, summary)
    assert summary["read"] == len(JPEGS) and summary["ended"] == "end of file"
    assert summary["seconds"] >= (len(JPEGS) - 1) / 30  # played at its own pace, not as fast as decoded
    assert summary["latency_ms"]["p95"] >= summary["latency_ms"]["median"] > 0
    found = [line for line in lines if not line["lost"]]
    assert found and all(len(line["point"]) == 2 and len(line["box"]) == 4 for line in found)


def test_a_program_and_an_opencv_tracker_from_a_box_follow_it_too(capsys, tmp_path, swan_video):
    lines, summary = _live(capsys, tmp_path, "--program", "table7", "--source", swan_video, "--max-frames", "3")
    _check_counts(lines, summary)
    assert 1 <= len(lines) <= 3
    assert summary["ended"] in ("max-frames", "end of file")
    lines, summary = _live(capsys, tmp_path, "--tracker", "kcf", "--box", "120,70,395,320", "--source", swan_video)
    _check_counts(lines, summary)
    assert summary["tracker"] == "kcf" and lines[0]["box"] is not None


def test_a_committee_follows_it_on_the_stream_and_through_the_api(capsys, tmp_path, swan_video, horse_committee):
    lines, summary = _live(capsys, tmp_path, "--program", horse_committee, "--source", swan_video, "--max-frames", "3")
    _check_counts(lines, summary)
    assert 1 <= len(lines) <= 3 and summary["tracker"] == "closed"
    run = brainprog.stream(swan_video, program=horse_committee, tracker="open", max_frames=3)
    steps = [step.as_json() for step in run]
    assert 1 <= len(steps) <= 3 and run.ended in ("max-frames", "end of file")
    assert isinstance(run.tracker.detector.committee, Committee)


def test_duration_ends_the_run_early(capsys, tmp_path, slow_video):
    lines, summary = _live(capsys, tmp_path, "--tracker", "open", "--source", slow_video, "--duration", "0.5")
    _check_counts(lines, summary)
    assert summary["ended"] == "duration" and summary["read"] < len(JPEGS)


def _interruptible():
    """In the child: SIGINT as a terminal's foreground command has it, even under a shell that ran the tests in
    the background (which starts them with SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_ends_the_stream_with_exit_130_and_a_summary(slow_video, taught):
    process = subprocess.Popen(
        [sys.executable, "-m", "brainprog", "track", "--model", str(taught), "--source", str(slow_video)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_interruptible,
    )
    first = json.loads(process.stdout.readline())
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert set(first) == KEYS and all(set(json.loads(line)) == KEYS for line in out.splitlines())
    assert "ended: interrupted" in err and err.strip().splitlines()[-1] == "brainprog: interrupted"


class _StallingStream(BaseHTTPRequestHandler):
    """An MJPEG camera over HTTP that sends five frames, then nothing, keeping the connection open."""

    def do_GET(self):
        self.send_response(200)
        self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
        self.end_headers()
        for jpeg in JPEGS[:5]:
            data = jpeg.read_bytes()
            self.wfile.write(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(data))
            self.wfile.write(data + b"\r\n")
            self.wfile.flush()
            time.sleep(0.05)
        self.server.release.wait(30)

    def log_message(self, *args):
        pass


@pytest.fixture
def stalling_url():
    server = ThreadingHTTPServer(("127.0.0.1", 0), _StallingStream)
    server.release = threading.Event()
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/camera.mjpg"
    server.release.set()
    server.shutdown()
    server.server_close()


def test_a_stalled_stream_is_one_line_and_exit_2(expect_one_line, run_cli, stalling_url):
    argv = ["track", "--tracker", "open", "--source", stalling_url, "--timeout", "1"]
    expect_one_line(run_cli(*argv), stalling_url, "no frame for 1 s", "stalled")


def test_a_stream_that_ends_is_one_line_and_exit_2(expect_one_line, run_cli, swan_video):
    url = swan_video.as_uri()  # FFmpeg reads file:// as a stream: no pacing, and its end is the stream's
    expect_one_line(run_cli("track", "--tracker", "open", "--source", url), url, "the stream ended after 25 frame(s)")


@pytest.mark.parametrize(
    "source, needle",
    [
        ("57", "OpenCV cannot open this camera"),
        ("missing.avi", "no such video file"),
        ("rtsp://127.0.0.1:9/none", "OpenCV cannot open this stream"),
    ],
    ids=["camera", "file", "url"],
)
def test_a_source_that_cannot_be_opened_is_one_line_and_exit_2(expect_one_line, run_cli, source, needle):
    expect_one_line(run_cli("track", "--tracker", "open", "--source", source), source, needle)


def test_a_file_that_is_not_a_video_is_one_line(expect_one_line, run_cli):
    expect_one_line(run_cli("track", "--source", JPEGS[0]), str(JPEGS[0]), "not a video file")


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--out", "x"], "--out applies to a recorded --video"),
        (["--start-frame", "3"], "--start-frame applies to a recorded --video"),
        (["--json", "-"], "standard output carries the per-frame lines"),
        (["--tracker", "csrt"], "needs a start box on a live stream"),
    ],
    ids=["out", "start-frame", "json-stdout", "csrt-without-box"],
)
def test_options_a_live_source_cannot_take_are_one_line(expect_one_line, run_cli, swan_video, extra, needle):
    expect_one_line(run_cli("track", "--source", swan_video, *extra), needle)


@pytest.mark.parametrize("option", ["--max-frames", "--duration", "--timeout"])
def test_live_options_need_a_live_source(expect_one_line, run_cli, option):
    expect_one_line(run_cli("track", "--video", SWAN, option, "3"), f"{option} applies to a live --source")
