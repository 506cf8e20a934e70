"""Reports rendered from a tiny real evolution, a short track and a bench of the sample swan."""

import json
import re
import shutil
import struct
import subprocess

import pytest

from brainprog import paths
from brainprog.cli import main
from brainprog.programs.export import RUN_FORMATS, SUFFIXES, export_loaded
from brainprog.programs.files import load_program_file
from brainprog.protocol.results import ResultsFolder

TINY = """
name = "tiny"
seed = 5
[data]
path = "{horses}"
resolution = [64, 48]
folds = 3
[protocol]
runs_per_fold = 1
[gp]
population = 10
generations = 2
"""
CHROMIUM = "chromium"


@pytest.fixture(scope="module")
def runs(tmp_path_factory, sample_dir):
    """An evolution folder, a track folder and a bench folder, made once for the module."""
    root = tmp_path_factory.mktemp("report_runs")
    config = root / "tiny.toml"
    config.write_text(TINY.replace("{horses}", str(sample_dir / "weizmann_horse")))
    assert main(["evolve", str(config), "--out", str(root / "evo"), "--jobs", "1", "--quiet"]) == 0
    swan = str(sample_dir / "davis2016-blackswan")
    program = str(root / "evo" / "best.json")
    track = ["track", "--program", program, "--video", swan, "--tracker", "closed", "--out", str(root / "track")]
    assert main(track) == 0
    bench = ["bench-trackers", "--program", program, "--videos", str(sample_dir), "--trackers", "closed", "csrt"]
    assert main(bench + ["--out", str(root / "bench")]) == 0
    return root


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def _check_page(out) -> str:
    """Every image of the page exists and is a PNG of sensible size, every figure written is on the page."""
    page = (out / "report.html").read_text()
    twin = (out / "report.md").read_text()
    sources = re.findall(r'<img src="([^"]+)"', page)
    assert sources and set(sources) == set(re.findall(r"!\[[^]]*\]\(([^)]+)\)", twin))
    for source in sources:
        width, height = _png_size(out / source)
        assert 300 <= width <= 3000 and 200 <= height <= 3000, (source, width, height)
    assert {f"figures/{p.name}" for p in (out / "figures").glob("*.png")} <= set(sources)
    return page


def test_an_evolution_report_shows_fig8_fig9_tables_and_detections(runs, tmp_path):
    out = tmp_path / "report"
    assert main(["report", str(runs / "evo"), "--out", str(out)]) == 0
    page = _check_page(out)
    for figure in ("fitness", "diversity", "complexity", "usage", "test_f"):
        assert f"figures/{figure}.png" in page, figure
    examples = sorted((out / "figures").glob("example_*.png"))
    assert len(examples) == 2
    assert "Table 7" in page and "EFI   =" in page and "seed" in page and "opencv" in page
    assert "F recomputed here" not in page  # the examples' F is the one the run recorded
    best = max(
        (json.loads(p.read_text()) for p in (runs / "evo").glob("fold*/run*/summary.json")),
        key=lambda s: s["train_f"],
    )
    assert f"F {max(best['test_f_per_image']):.3f}" in page and f"F {min(best['test_f_per_image']):.3f}" in page


def test_a_report_without_the_images_says_so(runs, tmp_path):
    moved = tmp_path / "evo"
    shutil.copytree(runs / "evo", moved)
    record = json.loads((moved / "experiment.json").read_text())
    record["config"]["data"]["path"] = str(tmp_path / "gone")
    (moved / "experiment.json").write_text(json.dumps(record))
    assert main(["report", str(moved)]) == 0
    page = _check_page(moved / "report")
    assert "Detection examples skipped" in page and "gone" in page


def test_a_track_report_shows_plots_statistics_strip_and_video(runs, tmp_path):
    out = tmp_path / "report"
    assert main(["report", str(runs / "track"), "--out", str(out)]) == 0
    page = _check_page(out)
    for figure in ("trajectory", "errors", "precision", "success"):
        assert f"figures/{figure}.png" in page, figure
    assert 'src="strip.png"' in page and "Tables 8-10" in page
    video = re.search(r'<video src="(annotated\.(webm|mp4))"', page)
    assert video and (out / video[1]).stat().st_size > 1000
    assert "(VP8, .webm)" in page or "(H.264, .mp4)" in page


def test_a_bench_report_puts_every_tracker_on_one_chart(runs, tmp_path, capsys):
    found = sorted(p.parent.name for p in (runs / "bench").glob("runs/*/*/summary.json"))
    references = ["frame_centre", "frozen_box", "oracle_truth_box", "oracle_truth_centroid", "oracle_truth_mask"]
    assert found == sorted(["closed", "csrt", *references])
    out = tmp_path / "report"
    assert main(["report", str(runs / "bench"), "--out", str(out)]) == 0
    assert "bench report:" in capsys.readouterr().out
    page = _check_page(out)
    assert "figures/precision.png" in page and "figures/success.png" in page
    assert page.count("<td>csrt</td>") >= 2 and page.count("<td>closed</td>") >= 2
    assert page.count("<td>oracle: truth box</td>") >= 2


@pytest.fixture(scope="module")
def taught(tmp_path_factory, sample_dir):
    """A taught model's folder with its references (two generations on the sample swan's first two frames)."""
    out = tmp_path_factory.mktemp("taught") / "model"
    argv = ["teach", "--video", str(sample_dir / "davis2016-blackswan"), "--frames", "0-1", "--out", str(out)]
    assert main([*argv, "--generations", "2", "--seed", "3", "--no-video"]) == 0
    return out


def test_a_taught_model_report_shows_the_references_as_teach_prints_them(taught, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "report"
    assert main(["report", str(taught), "--out", str(out)]) == 0
    page = _check_page(out)
    scores = page[page.index("<h2>Scores</h2>") : page.index("<h2>Trajectory")]
    for label in ("taught", "csrt", "kcf", "frozen box", "frame centre", "oracle: truth box", "oracle: truth mask"):
        assert scores.count(f"<td>{label}</td>") == 2, label  # both score tables
    for header in ("OTB P@20px", "DAVIS J", "gaze inside", "+offset gaze inside", "+offset gaze P@20px", "fps"):
        assert f"<th>{header}</th>" in scores, header
    assert "<h2>Model settings</h2>" in page and "<td>localisation.threshold</td>" in page


def test_a_taught_model_report_fits_the_page_width_in_headless_chromium(taught, tmp_path):
    binary = shutil.which(CHROMIUM)
    if binary is None:
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium)")
    out = tmp_path / "report"
    assert main(["report", str(taught), "--out", str(out)]) == 0
    measure = (
        "<script>window.addEventListener('load', function () { document.body.dataset.overflow = "
        "Array.from(document.querySelectorAll('.wide, pre')).filter(function (e) "
        "{ return e.scrollWidth > e.clientWidth; }).length; });</script>"
    )
    page = out / "report.html"
    page.write_text(page.read_text().replace("</body>", measure + "</body>"))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run(
        [binary, *flags, "--window-size=1200,3000", "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
        check=True,
        timeout=120,
        capture_output=True,
        text=True,
    )
    assert 'data-overflow="0"' in dom.stdout, "a table or a code block is wider than the page"


def test_an_unknown_or_missing_folder_is_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    for folder in (tmp_path / "empty", tmp_path / "missing"):
        assert main(["report", str(folder)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and str(folder) in err
    assert list((tmp_path / "empty").iterdir()) == []


def test_the_report_writes_only_inside_out_and_keeps_what_is_there(runs, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    before = {p: p.stat().st_mtime_ns for p in (runs / "track").rglob("*")}
    assert main(["report", str(runs / "track"), "--out", str(out)]) == 0
    assert (out / "mine.txt").read_text() == "keep me"
    assert {p: p.stat().st_mtime_ns for p in (runs / "track").rglob("*")} == before


def test_the_page_loads_every_image_in_headless_chromium(runs, tmp_path):
    binary = shutil.which(CHROMIUM)
    if binary is None:
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium)")
    out = tmp_path / "report"
    assert main(["report", str(runs / "track"), "--out", str(out)]) == 0
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--virtual-time-budget=5000",
    ]
    url = (out / "report.html").as_uri()
    shot = tmp_path / "page.png"
    subprocess.run(
        [binary, *flags, "--window-size=1200,3000", f"--screenshot={shot}", url],
        check=True,
        timeout=120,
        capture_output=True,
    )
    assert _png_size(shot) == (1200, 3000)
    dom = subprocess.run([binary, *flags, "--dump-dom", url], check=True, timeout=120, capture_output=True, text=True)
    images = len(re.findall(r"<img ", dom.stdout))
    assert images >= 5 and f'data-images="{images}/{images}"' in dom.stdout and 'class="missing"' not in dom.stdout


def test_a_track_report_shows_the_committee_the_tracker_ran(horse_committee, sample_dir, tmp_path):
    track = tmp_path / "track"
    argv = ["track", "--program", str(horse_committee), "--video", str(sample_dir / "davis2016-blackswan")]
    assert main([*argv, "--no-video", "--out", str(track)]) == 0
    assert main(["report", str(track), "--out", str(tmp_path / "report")]) == 0
    page = _check_page(tmp_path / "report")
    assert "a committee of 5 programs, rule mean, weights 2, 1, 1, 1, 1, proto-object threshold 0.3" in page
    assert page.count("MEMBER = ") == 5 and "COMMITTEE = " in page and "EFI   = " in page
    summary = json.loads((track / "summary.json").read_text())
    summary["committee"]["rule"] = "median"
    (track / "summary.json").write_text(json.dumps(summary))
    assert main(["report", str(track), "--out", str(tmp_path / "again")]) == 0
    assert (
        "its committee cannot be read (rule &quot;median&quot; is not one of mean, rank)"
        in (tmp_path / "again" / "report.html").read_text()
    )


def test_an_evolution_report_shows_a_handed_on_committee_and_its_members(horse_committee, tmp_path):
    results = tmp_path / "horse_5fold_prior"
    shutil.copytree(paths.checkout_root() / "results" / "horse_5fold_prior", results)
    committee = load_program_file(horse_committee)
    for fmt in RUN_FORMATS:
        export_loaded(committee, fmt, results / f"best{SUFFIXES[fmt]}")
    assert main(["report", str(results), "--out", str(tmp_path / "report")]) == 0
    twin = (tmp_path / "report" / "report.md").read_text()
    assert "The handed-on committee" in twin and "Handed-on: a committee of 5 programs, rule mean" in twin
    best = ResultsFolder(results).best_per_fold()[0]
    assert f"member 1 (fold 0, run {best.run}, training F {best.train_f:.3f}, test F" in twin
    assert twin.count("MEMBER = ") == 5 and "member 5 (fold 4" in twin
