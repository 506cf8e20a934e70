"""The C++ export: compiled against OpenCV's C++ library, it finds what the Python engine finds.

The reference is the engine as installed (the OpenCV wheel, which hands float32 resizes to Intel IPP)
and the engine with IPP switched off (``cv2.ipp.setUseIPP(False)``): the same OpenCV code paths as a
C++ library built without IPP (Debian's), so the port itself is checked to a few float32 ulps.
"""

import json
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import cv2
import numpy as np
import pytest

from brainprog import paths
from brainprog.ads.saliency import StreamParams
from brainprog.cli import main
from brainprog.datasets.readers import read_rgb
from brainprog.evolution.variation import random_program
from brainprog.geometry import mask_centroid
from brainprog.primitives import PRIMITIVES, TERMINALS
from brainprog.primitives.registry import DERIVATIVES
from brainprog.programs import cpp_export
from brainprog.programs.committee import Committee
from brainprog.programs.export import export_committee, export_program, output_format
from brainprog.programs.files import load_program_file, save_committee_file
from brainprog.programs.json_form import LoadedProgram
from brainprog.tracking.detectors import ADSDetector, resolve_detector

TABLE7 = paths.builtin_program("table7")
HORSE = paths.checkout_root() / "results" / "horse_5fold_prior" / "best.json"
KERNEL_TREES = {
    "EVO_O": ["supr", "Dxx_Ir", ["sub", "Dyy_Ig", ["add", "Dxy_Ib", ["add", "G1_Iv", "G2_Is"]]]],
    "EVO_C": ["abs_add", ["complement", ["exp", "Ir"]], ["abs_sub", ["square", "byopon"], ["log2", "Ih"]]],
    "EVO_S": [
        "add",
        ["sub", ["skeleton", "Ig"], ["top_hat", ["boundary", ["hitmiss_disk", ["perim", "Ik"]]]]],
        ["sub", ["close", ["floor", ["erode_diamond", ["open", "Ib"]]]], ["bottom_hat", ["round", ["ceil", "Ic"]]]],
    ],
    "EFI": ["add", ["add", "CM_O", "CM_C"], ["mul", "CM_S", ["div", "CM_I", ["half", "Dx_CM_I"]]]],
}
"""A program reading what the shipped programs do not (with them, every kernel and most terminals)."""
OTHER = StreamParams(levels=7, centres=(1, 3), deltas=(2,), cm_level=1, proto_threshold=0.55)
"""Skeleton parameters other than the shipped programs' (their maps at another pyramid level)."""
LIBRARIES = ("opencv_core", "opencv_imgproc", "opencv_imgcodecs")
SM_TOLERANCE = {"ipp": 1e-2, "no_ipp": 1e-5, "random": 1e-3, "rank": 1e-3}
"""Largest |SM difference| allowed, relative to max(1, max |SM|). With IPP on, its float32 resize (1 ulp off
OpenCV's own) moves N(.)'s local maxima on plateaus; with IPP off only exp differs (NumPy's own SIMD exp
against the export's exp32, an ulp or two), which chains of exp in random programs grow to a few 1e-4. A
committee's rank map moves by 1 / (distinct values - 1), about 7e-5 on these horses, for each pair of a
member's values that an ulp makes equal or unequal: ``rank`` allows some such pairs with IPP off."""


def _toolchain() -> tuple[list[str], str]:
    """The compile command's fixed part, or why there is none (a skip reason)."""
    compiler = shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        return [], "no C++ compiler (g++ or c++) on PATH"
    if shutil.which("pkg-config") is None:
        return [], "no pkg-config to find OpenCV's C++ library"
    flags = subprocess.run(["pkg-config", "--cflags", "opencv4"], capture_output=True, text=True)
    if flags.returncode != 0:
        return [], "no OpenCV C++ library (pkg-config opencv4 fails; apt-get install libopencv-dev)"
    found = subprocess.run(["pkg-config", "--libs-only-L", "opencv4"], capture_output=True, text=True).stdout
    return [
        compiler,
        "-std=c++17",
        "-O1",
        "-ffp-contract=off",
        "-fno-math-errno",
        "-fno-trapping-math",
        *flags.stdout.split(),
        *found.split(),
    ], ""


COMPILE, NO_TOOLCHAIN = _toolchain()
needs_toolchain = pytest.mark.skipif(bool(NO_TOOLCHAIN), reason=NO_TOOLCHAIN)


def build(program, params, folder, meta=None, *, cmake=False):
    """Export ``program`` into ``folder`` and compile it with g++, or with cmake and the CMakeLists.txt written
    next to it; the executable."""
    folder.mkdir(parents=True, exist_ok=True)
    return compile_source(export_program(program, params, "cpp", folder / "best.cpp", meta), cmake=cmake)


def compile_source(source, *, cmake=False):
    """Compile an exported ``source`` (``best.cpp``) with g++, or with cmake and its CMakeLists.txt; the executable."""
    folder = source.parent
    if cmake:
        steps = [["cmake", "-S", str(folder), "-B", str(folder / "build")], ["cmake", "--build", str(folder / "build")]]
        executable = folder / "build" / "best"
    else:
        executable = folder / "best"
        steps = [[*COMPILE, str(source), "-o", str(executable), *(f"-l{name}" for name in LIBRARIES)]]
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return executable


def run_cpp(executable, images, folder):
    """The C++ program on a folder of images in one run: per image, (centroid, peak (x, y), max |SM|,
    pixel count, proto-object, SM)."""
    frames, out = folder / "frames", folder / "out"
    for path in (frames, out):
        shutil.rmtree(path, ignore_errors=True)
        path.mkdir(parents=True)
    for image in images:
        (frames / image.name).symlink_to(image)
    done = subprocess.run([str(executable), "--frames", str(frames), str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"{len(images)} frames" in done.stderr and "ms per frame" in done.stderr
    lines = done.stdout.splitlines()
    assert [line.split()[0] for line in lines] == [image.name for image in images]
    found = []
    for line, image in zip(lines, images):
        fields = (out / f"{image.stem}.txt").read_text().split()
        assert fields[0] == "peak" and fields[3] == "|SM|" and fields[5] == "pixels"
        proto = cv2.imread(str(out / f"{image.stem}.png"), cv2.IMREAD_UNCHANGED)
        assert set(np.unique(proto)) <= {0, 255}
        centroid = tuple(float(v) for v in line.split()[1:])
        peak, value, pixels = (int(fields[1]), int(fields[2])), float(fields[4]), int(fields[6])
        found.append((centroid, peak, value, pixels, proto == 255, cv2.imread(str(out / f"{image.stem}.tiff"), -1)))
    return found


@contextmanager
def ipp(on: bool):
    before = cv2.ipp.useIPP()
    cv2.ipp.setUseIPP(on)
    try:
        yield
    finally:
        cv2.ipp.setUseIPP(before)


def compare(found, detector, images, ipp_on, tolerance=None):
    """Every image: the same peak within one pixel, proto-object IoU >= 0.99, SM within SM_TOLERANCE, the
    centroid of the proto-object; the worst (peak distance, IoU, SM difference)."""
    tolerance = SM_TOLERANCE["ipp" if ipp_on else "no_ipp"] if tolerance is None else tolerance
    worst_peak, worst_iou, worst_sm = 0, 1.0, 0.0
    for (centroid, peak, value, pixels, proto, saliency), image in zip(found, images):
        with ipp(ipp_on):
            expected = detector.detect(read_rgb(image))
        assert proto.shape == expected.proto_object.shape and pixels == np.count_nonzero(proto)
        assert saliency.dtype == np.float32 and saliency.shape == expected.saliency.shape
        distance = max(abs(peak[0] - expected.peak[0]), abs(peak[1] - expected.peak[1]))
        iou = np.count_nonzero(proto & expected.proto_object) / np.count_nonzero(proto | expected.proto_object)
        scale = max(1.0, float(np.abs(expected.saliency).max()))
        difference = float(np.abs(saliency - expected.saliency).max()) / scale
        assert distance <= 1 and iou >= 0.99, (image.name, peak, expected.peak, iou)
        assert difference <= tolerance and abs(value - expected.peak_value) <= tolerance * scale, image.name
        assert np.allclose(centroid, mask_centroid(proto), atol=1e-3)
        worst_peak, worst_iou, worst_sm = max(worst_peak, distance), min(worst_iou, iou), max(worst_sm, difference)
    return worst_peak, worst_iou, worst_sm


def kernel_program(folder):
    """The KERNEL_TREES program, through a program file in ``folder``."""
    (folder / "kernels.json").write_text(json.dumps({**json.loads(TABLE7.read_text()), "trees": KERNEL_TREES}))
    return load_program_file(folder / "kernels.json").program


@pytest.fixture(scope="module")
def horses(sample_dir):
    return sorted((sample_dir / "weizmann_horse" / "images").glob("*.jpg"))


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """table7 (built with its CMakeLists.txt when cmake is there, else g++), the checked-in horse program and
    the KERNEL_TREES program (g++), compiled side by side."""
    if NO_TOOLCHAIN:
        pytest.skip(NO_TOOLCHAIN)
    root = tmp_path_factory.mktemp("cpp")
    table7, horse = load_program_file(TABLE7), load_program_file(HORSE)
    kernels = kernel_program(root)
    nasty = {"note": 'a */ b \\ c \n d "\\', "x\\": "\\"}  # metadata cannot break the comments
    with ThreadPoolExecutor(2) as pool:
        made = [
            pool.submit(
                build, table7.program, table7.params, root / "table7", nasty, cmake=bool(shutil.which("cmake"))
            ),
            pool.submit(build, horse.program, horse.params, root / "horse", horse.meta),
            pool.submit(build, kernels, None, root / "kernels"),
        ]
        made = [job.result() for job in made]
        executables = dict(zip(("table7", "horse", "kernels"), made))
    return executables


@pytest.fixture(scope="module")
def shipped_results(shipped, horses, tmp_path_factory):
    """What each shipped program's C++ finds on the 30 sample horses (one run each)."""
    return {name: run_cpp(executable, horses, tmp_path_factory.mktemp(name)) for name, executable in shipped.items()}


@pytest.fixture(scope="module")
def committees(horse_committee, tmp_path_factory):
    """Three committees in C++ (g++, side by side) and what each finds on the 30 sample horses: ``horse``, the
    five per-fold programs of horse_5fold_prior (rule mean, weighted, at 160x120); ``mixed``, table7 and the
    handed-on horse program at two skeletons (maps of two sizes) and once more at weight 0; ``rank``, the horse
    program at the two skeletons, rule rank. (A rank map moves by 1 / (distinct values - 1) where a member's
    ulp makes two values equal: with table7's exp, 5e-4 with IPP off. The rank committee's members run no exp.)"""
    if NO_TOOLCHAIN:
        pytest.skip(NO_TOOLCHAIN)
    root = tmp_path_factory.mktemp("committees")
    horse = load_program_file(HORSE)
    at_other = LoadedProgram(horse.program, OTHER)
    made = {
        "horse": load_program_file(horse_committee),
        "mixed": Committee([load_program_file(TABLE7), at_other, horse], weights=(1.0, 2.0, 0.0), proto_threshold=0.4),
        "rank": Committee([at_other, horse], rule="rank"),
    }

    def built(name):
        (root / name).mkdir()
        return compile_source(export_committee(made[name], "cpp", root / name / "best.cpp"))

    with ThreadPoolExecutor(2) as pool:
        executables = dict(zip(made, pool.map(built, made)))
    horses = sorted((paths.sample_dir() / "weizmann_horse" / "images").glob("*.jpg"))
    return {name: (made[name], run_cpp(executables[name], horses, root / name)) for name in made}


# --- no compiler needed ---------------------------------------------------------


def test_every_kernel_has_a_cpp_form():
    kernels = {p.function.__name__ for p in PRIMITIVES.values()} | {kernel for kernel, _ in DERIVATIVES.values()}
    assert kernels <= set(cpp_export.KERNELS)


def test_the_suffix_and_the_verb_name_the_cpp_form(tmp_path, capsys):
    assert output_format(None, tmp_path / "best.cpp") == "cpp"
    assert main(["export", str(TABLE7), "--out", str(tmp_path / "t7.cpp")]) == 0
    source = (tmp_path / "t7.cpp").read_text()
    cmake = (tmp_path / "CMakeLists.txt").read_text()
    assert "add_executable(t7 t7.cpp)" in cmake and "find_package(OpenCV REQUIRED" in cmake
    assert "// EFI   = |(Dx(Dx(CM_C))" in source and "int main(int argc, char** argv)" in source
    assert "const cv::Mat c1 = k::thresh(rgopon);  // 1 above the image mean, else 0" in source  # bounded
    assert "const cv::Mat c3 = finite(k::scaled_exp(c2, 0.39));  // exponential of k times the image" in source
    assert "(cpp)" in capsys.readouterr().out


@pytest.mark.parametrize(
    "trees, message",
    [
        ({"EFI": ["sub", "CM_C", "CM_S"]}, "does not know the primitive 'perim'"),
        ({"EVO_C": "Iap", "EFI": "CM_C"}, "reads Iap"),
    ],
)
def test_what_the_cpp_export_cannot_run_is_refused_in_one_line(tmp_path, capsys, monkeypatch, trees, message):
    monkeypatch.delitem(cpp_export.KERNELS, "perim")
    data = json.loads(TABLE7.read_text())
    data["trees"].update(trees)
    (tmp_path / "p.json").write_text(json.dumps(data))
    assert main(["export", str(tmp_path / "p.json"), "--out", str(tmp_path / "p.cpp")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not (tmp_path / "p.cpp").exists()


def test_a_committees_cpp_source_holds_every_member_and_refuses_what_it_cannot_run(tmp_path, capsys, monkeypatch):
    kernels = LoadedProgram(kernel_program(tmp_path), StreamParams())
    committee = Committee([load_program_file(TABLE7), kernels], weights=(1.0, 2.0))
    save_committee_file(tmp_path / "c.json", committee)
    assert main(["export", str(tmp_path / "c.json"), "--out", str(tmp_path / "c.cpp")]) == 0
    source = (tmp_path / "c.cpp").read_text()
    assert "namespace m1 {" in source and "}  // namespace m2" in source and "int main(int argc" in source
    assert "const std::vector<double> WEIGHTS{1.0, 2.0};" in source and "constexpr bool RANK = false;" in source
    assert (
        "// Member 2 (namespace m2), skeleton:" in source
        and "add_executable(c c.cpp)" in (tmp_path / "CMakeLists.txt").read_text()
    )
    monkeypatch.delitem(cpp_export.KERNELS, "perim")
    capsys.readouterr()
    assert main(["export", str(tmp_path / "c.json"), "--out", str(tmp_path / "d.cpp")]) == 2
    err = capsys.readouterr().err
    assert "member 2: the C++ export does not know the primitive 'perim'" in err and err.count("\n") == 1
    assert not (tmp_path / "d.cpp").exists()


# --- compiled --------------------------------------------------------------------


@needs_toolchain
@pytest.mark.parametrize("name", ["table7", "horse"])
@pytest.mark.parametrize("ipp_on", [True, False], ids=["ipp", "no_ipp"])
def test_the_shipped_programs_in_cpp_find_what_the_engine_finds(shipped_results, horses, name, ipp_on):
    detector = resolve_detector(str(TABLE7 if name == "table7" else HORSE))
    compare(shipped_results[name], detector, horses, ipp_on)


@needs_toolchain
def test_every_kernel_in_cpp_computes_what_numpy_and_opencv_compute(shipped_results, horses, tmp_path):
    """With the shipped programs, every kernel: against the engine with IPP off (see the module's docstring)."""
    programs = [load_program_file(path).program for path in (TABLE7, HORSE)] + [kernel_program(tmp_path)]
    used = set()
    for tree in (program.tree(kind) for program in programs for kind in [*program.used_kinds(), "EFI"]):
        for node in tree:
            if node.name in PRIMITIVES:
                used.add(PRIMITIVES[node.name].function.__name__)
            elif node.name in TERMINALS and TERMINALS[node.name].derivative:
                used.add(TERMINALS[node.name].derivative)
    assert set(cpp_export.KERNELS) - used == {"binary"}  # what perim and skeleton call
    detector = ADSDetector("kernels", program=programs[-1])
    compare(shipped_results["kernels"], detector, horses, False, SM_TOLERANCE["random"])


@needs_toolchain
def test_one_image_writes_the_proto_object_and_prints_the_peak(shipped, shipped_results, horses, tmp_path):
    out = subprocess.run(
        [str(shipped["horse"]), str(horses[0]), str(tmp_path / "m.png")], capture_output=True, text=True, check=True
    ).stdout
    _, peak, value, pixels, proto, _ = shipped_results["horse"][0]
    assert out == f"peak {peak[0]} {peak[1]} |SM| {value:.9g} pixels {pixels}\n"
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "m.png"), cv2.IMREAD_UNCHANGED) == 255, proto)


@needs_toolchain
def test_the_cpp_program_reports_bad_arguments(shipped, tmp_path):
    usage = subprocess.run([str(shipped["table7"])], capture_output=True, text=True)
    missing = subprocess.run(
        [str(shipped["table7"]), str(tmp_path / "none.png"), "o.png"], capture_output=True, text=True
    )
    empty = subprocess.run([str(shipped["table7"]), "--frames", str(tmp_path)], capture_output=True, text=True)
    assert usage.returncode == 2 and "usage" in usage.stderr
    assert missing.returncode == 2 and "cannot read image" in missing.stderr
    assert empty.returncode == 2 and "no image files" in empty.stderr


@needs_toolchain
@pytest.mark.slow
def test_random_programs_in_cpp_find_what_the_engine_finds(tmp_path, horses):
    """Random programs against the engine with IPP off: some divide by near-zero second derivatives, where
    IPP's 1-ulp resize differences grow into another proto-object (the port is not what differs there)."""
    rng = np.random.default_rng(1)
    programs = [random_program(rng, 1, 6) for _ in range(6)]
    assert set().union(*(p.used_kinds() for p in programs)) == {"EVO_O", "EVO_C", "EVO_S"}
    with ThreadPoolExecutor(2) as pool:
        executables = list(pool.map(lambda i: build(programs[i], None, tmp_path / f"p{i}"), range(len(programs))))
    for index, (program, executable) in enumerate(zip(programs, executables)):
        found = run_cpp(executable, horses, tmp_path)
        compare(found, ADSDetector(f"random{index}", program=program), horses, False, SM_TOLERANCE["random"])


@needs_toolchain
@pytest.mark.parametrize("name", ["horse", "mixed", "rank"])
@pytest.mark.parametrize("ipp_on", [True, False], ids=["ipp", "no_ipp"])
def test_committees_in_cpp_find_what_the_engine_finds(committees, horses, horse_committee, name, ipp_on):
    """Every member and the combination in C++ against the engine's committee: the same peak, proto-object IoU,
    SM within the tolerance of a single program."""
    committee, found = committees[name]
    detector = resolve_detector(str(horse_committee)) if name == "horse" else ADSDetector(name, committee=committee)
    assert detector.committee is not None and found[0][5].shape == detector.detect(read_rgb(horses[0])).saliency.shape
    compare(found, detector, horses, ipp_on, SM_TOLERANCE["rank"] if name == "rank" and not ipp_on else None)
