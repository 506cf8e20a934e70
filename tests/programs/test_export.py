"""Export: the standalone module equals the interpreter; text, JSON, all forms; export and show verbs."""

import ast
import importlib.util
import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from brainprog import paths
from brainprog.ads.saliency import StreamParams
from brainprog.cli import main
from brainprog.datasets.readers import read_rgb
from brainprog.errors import ProgramError
from brainprog.evolution.variation import random_program
from brainprog.programs.export import export_program, program_python, write_all_forms
from brainprog.programs.files import load_program_file, save_program_file
from brainprog.programs.run import detect

TABLE7 = paths.builtin_program("table7")
PARAMS = [StreamParams(), StreamParams(levels=7, centres=(1, 3), deltas=(2,), cm_level=1, proto_threshold=0.55)]


@pytest.fixture(scope="module")
def images(sample_dir):
    folder = sample_dir / "weizmann_horse" / "images"
    return [read_rgb(p) for p in sorted(folder.iterdir())[::10]]


def import_module(path, name="exported"):
    """Import an exported module from its file (tests exec exported code; the loader never does)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_same_as_interpreter(module, program, params, rgb):
    expected = detect(program, rgb, params)
    saliency = module.saliency_map(rgb)
    assert saliency.dtype == np.float32 and saliency.shape == expected.saliency.shape
    assert float(np.max(np.abs(saliency - expected.saliency))) <= 1e-5
    mask = module.proto_object(rgb)
    assert mask.dtype == bool
    np.testing.assert_array_equal(mask, expected.proto_object)


def test_exported_module_equals_the_interpreter_on_many_random_programs(tmp_path, images):
    rng = np.random.default_rng(2024)
    used = set()
    for index in range(60):
        program = random_program(rng, 1, 6)
        params = PARAMS[index % 2]
        path = export_program(program, params, "python", tmp_path / f"p{index}.py")
        module = import_module(path, f"exported{index}")
        used |= set(program.used_kinds())
        assert_same_as_interpreter(module, program, params, images[index % len(images)])
    assert used == {"EVO_O", "EVO_C", "EVO_S"}


def test_exported_table7_equals_the_interpreter(tmp_path, images):
    loaded = load_program_file(TABLE7)
    module = import_module(export_program(loaded.program, loaded.params, "python", tmp_path / "t7.py"))
    for rgb in images:
        assert_same_as_interpreter(module, loaded.program, loaded.params, rgb)


def test_exported_module_imports_only_numpy_and_opencv(tmp_path):
    program = random_program(np.random.default_rng(5), 3, 5)
    tree = ast.parse(program_python(program))
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    assert imported == {"sys", "cv2", "numpy"}
    assert not [node for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]


def test_exported_script_writes_the_proto_object_without_brainprog(tmp_path, sample_dir):
    loaded = load_program_file(TABLE7)
    data = json.loads(TABLE7.read_text())
    data["trees"]["EFI"] = ["sub", "CM_C", ["half", "CM_I"]]
    (tmp_path / "p.json").write_text(json.dumps(data))
    program = load_program_file(tmp_path / "p.json").program
    script = export_program(program, loaded.params, "python", tmp_path / "best.py")
    image = sample_dir / "weizmann_horse" / "images" / "horse001.jpg"
    blocked = (
        "import runpy, sys; sys.modules['brainprog'] = sys.modules['primitives'] = None; "
        "sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name='__main__')"
    )
    subprocess.run(
        [sys.executable, "-c", blocked, str(script), str(image), str(tmp_path / "out.png")],
        check=True,
        cwd=tmp_path,
        capture_output=True,
    )
    written = cv2.imread(str(tmp_path / "out.png"), cv2.IMREAD_UNCHANGED)
    expected = detect(program, cv2.cvtColor(cv2.imread(str(image)), cv2.COLOR_BGR2RGB)).proto_object
    assert set(np.unique(written)) <= {0, 255}
    np.testing.assert_array_equal(written == 255, expected)


def test_exported_script_reports_bad_arguments(tmp_path):
    script = export_program(load_program_file(TABLE7).program, None, "python", tmp_path / "best.py")
    usage = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    missing = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "none.png"), "out.png"], capture_output=True, text=True
    )
    assert usage.returncode == 2 and "usage" in usage.stderr
    assert missing.returncode == 2 and "cannot read image" in missing.stderr


def test_metadata_cannot_break_the_exported_files(tmp_path, images):
    program = load_program_file(TABLE7).program
    meta = {'key"""\n': 'a """ b \\ c \\u00e9 \u00e9 \n d' + "\\" * 300, "numbers": np.arange(3), "x\\": "\\"}
    module = import_module(export_program(program, None, "python", tmp_path / "m.py", meta))
    assert_same_as_interpreter(module, program, StreamParams(), images[0])
    export_program(program, None, "text", tmp_path / "m.txt", meta)
    assert load_program_file(tmp_path / "m.txt").program.key() == program.key()
    export_program(program, None, "json", tmp_path / "m.json", meta)
    assert load_program_file(tmp_path / "m.json").meta["numbers"] == [0, 1, 2]


def test_write_all_forms_into_a_run_folder_and_to_a_prefix(tmp_path, images):
    program = random_program(np.random.default_rng(8), 2, 5)
    params = PARAMS[1]
    written = write_all_forms(tmp_path, program, params, {"test_f": 0.5})
    assert sorted(p.name for p in written.values()) == ["best.json", "best.py", "best.txt"]
    exact = load_program_file(tmp_path / "best.json")
    assert exact.program.key() == program.key() and exact.params == params and exact.meta == {"test_f": 0.5}
    from_text = load_program_file(tmp_path / "best.txt")
    assert from_text.params == params
    np.testing.assert_array_equal(
        detect(from_text.program, images[0], params).saliency, detect(program, images[0], params).saliency
    )
    assert_same_as_interpreter(import_module(tmp_path / "best.py"), program, params, images[0])
    prefixed = write_all_forms(tmp_path / "runs" / "fold1_run0", program, params)
    assert sorted(p.name for p in prefixed.values()) == ["fold1_run0.json", "fold1_run0.py", "fold1_run0.txt"]


def test_text_form_marks_unused_trees_and_reports_counts(tmp_path):
    path = export_program(load_program_file(TABLE7).program, None, "text", tmp_path / "t7.txt")
    text = path.read_text()
    assert "EVO_O = supr(Dx(Dx(Ib)), Dy(Iy))    [unused]" in text
    assert "EVO_C = thresh(exp(sqrt(exp(sqrt(thresh(rgopon)), 0.39)), 0.39))\n" in text
    assert "# EFI    15 nodes, depth  7, reads CM_C" in text
    assert "unused (the EFI does not read CM_S)" in text


def test_unknown_export_format_is_a_program_error(tmp_path):
    with pytest.raises(ProgramError, match="unknown export format"):
        export_program(load_program_file(TABLE7).program, None, "pdf", tmp_path / "x.pdf")


# --- the export and show verbs ----------------------------------------------------


def test_export_verb_from_a_run_folder_in_every_format(tmp_path, capsys):
    run = tmp_path / "run0"
    save_program_file(run / "best.json", load_program_file(TABLE7).program)
    for fmt, name in (("text", "a.txt"), ("python", "a.py"), ("json", "a.json")):
        assert main(["export", str(run), "--format", fmt, "--out", str(tmp_path / name)]) == 0
        assert load_program_file(tmp_path / "a.json" if fmt == "json" else TABLE7).program
    assert main(["export", str(TABLE7), "--out", str(tmp_path / "s.json"), "--simplify"]) == 0
    simplified = load_program_file(tmp_path / "s.json")
    assert str(simplified.program.tree("EVO_O")) == "Ir" and simplified.meta["simplified"]
    assert "wrote" in capsys.readouterr().out


def test_show_verb_prints_the_readable_form(capsys):
    assert main(["show", str(TABLE7)]) == 0
    out = capsys.readouterr().out
    assert "EFI   = |(Dx(Dx(CM_C))" in out and "reads CM_C" in out and "nodes, depth" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["show", "{tmp}/missing.json"], "no such program file"),
        (["show", "{tmp}/bad.json"], "not valid JSON"),
        (["show", "{tmp}"], "without best.json"),
        (["export", "{table7}", "--out", "{tmp}/x.pdf"], "cannot tell the format"),
        (["export", "{tmp}/bad.txt", "--out", "{tmp}/x.py"], "unknown function"),
    ],
)
def test_verb_errors_exit_2_with_one_line(tmp_path, capsys, argv, message):
    (tmp_path / "bad.json").write_text('{"format": ')
    (tmp_path / "bad.txt").write_text("EVO_O = blur(Ir)\n")
    argv = [a.format(tmp=tmp_path, table7=TABLE7) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("brainprog: error: ") and message in err and err.count("\n") == 1


def test_exported_script_runs_at_the_recorded_resolution_like_brainprog(tmp_path, sample_dir):
    from brainprog.programs.export import write_all_forms
    from brainprog.tracking.detectors import resolve_detector

    data = json.loads(TABLE7.read_text())
    data["trees"]["EFI"] = ["sub", "CM_C", ["half", "CM_I"]]
    (tmp_path / "p.json").write_text(json.dumps(data))
    loaded = load_program_file(tmp_path / "p.json")
    write_all_forms(tmp_path / "best", loaded.program, loaded.params, {"resolution": [64, 48]})
    image = sample_dir / "weizmann_horse" / "images" / "horse001.jpg"
    subprocess.run(
        [sys.executable, str(tmp_path / "best.py"), str(image), str(tmp_path / "out.png")],
        check=True,
        capture_output=True,
    )
    written = cv2.imread(str(tmp_path / "out.png"), cv2.IMREAD_UNCHANGED) == 255
    rgb = cv2.cvtColor(cv2.imread(str(image)), cv2.COLOR_BGR2RGB)
    expected = resolve_detector(str(tmp_path / "best.json")).detect(rgb).proto_object
    np.testing.assert_array_equal(written, expected)
    native = detect(loaded.program, rgb, loaded.params).proto_object
    assert not np.array_equal(written, native)
