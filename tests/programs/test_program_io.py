"""Program files: JSON and text round trips, hand edits, one-line errors, and a fuzzed loader."""

import builtins
import contextlib
import json
import pickle
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brainprog import paths, primitives
from brainprog.ads.saliency import StreamParams
from brainprog.datasets.readers import read_rgb
from brainprog.errors import ProgramError
from brainprog.evolution.variation import random_program
from brainprog.programs.files import load_program_file, save_program_file
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.run import detect
from brainprog.programs.text_form import program_from_text, program_text, tree_from_text
from brainprog.programs.trees import KIND_NAMES

TABLE7 = paths.builtin_program("table7")
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def images(sample_dir):
    folder = sample_dir / "weizmann_horse" / "images"
    return [read_rgb(p) for p in sorted(folder.iterdir())[:2]]


@contextlib.contextmanager
def no_code_execution():
    """Make eval, exec, compile and pickle.loads fail loudly inside the block."""

    def refuse(*args, **kwargs):
        raise AssertionError("the program loader tried to run code")

    with contextlib.ExitStack() as stack:
        for name in ("eval", "exec", "compile"):
            stack.enter_context(mock.patch.object(builtins, name, refuse))
        stack.enter_context(mock.patch.object(pickle, "loads", refuse))
        yield


def table7_dict() -> dict:
    return json.loads(TABLE7.read_text())


def test_table7_round_trips_through_json(tmp_path):
    first = load_program_file(TABLE7)
    save_program_file(tmp_path / "p.json", first.program, params=first.params, meta=first.meta)
    second = load_program_file(tmp_path / "p.json")
    assert second.program.key() == first.program.key()
    assert second.params == first.params and second.meta == first.meta


def test_table7_text_form_reads_back_to_the_same_trees(tmp_path):
    first = load_program_file(TABLE7)
    path = tmp_path / "p.txt"
    path.write_text(program_text(first.program, first.params, first.meta))
    assert load_program_file(path).program.key() == first.program.key()


def test_random_programs_round_trip_through_json_and_text(tmp_path, images):
    rng = np.random.default_rng(11)
    params = StreamParams(levels=7, centres=(1, 2), deltas=(2, 3), cm_level=1, proto_threshold=0.45)
    for index in range(12):
        program = random_program(rng, 1, 5)
        save_program_file(tmp_path / "p.json", program, params=params)
        assert load_program_file(tmp_path / "p.json").program.key() == program.key()
        (tmp_path / "p.txt").write_text(program_text(program, params))
        loaded = load_program_file(tmp_path / "p.txt")
        assert loaded.params == params
        assert loaded.program.text_lines() == program.text_lines()
        # Dx(Ib) may read back as the terminal Dx_Ib instead of Dx applied to Ib: same values.
        before, after = detect(program, images[index % 2], params), detect(loaded.program, images[index % 2], params)
        np.testing.assert_array_equal(before.saliency, after.saliency)


def test_every_primitive_template_is_read_back_from_text():
    for kind in primitives.TREE_KINDS:
        image = f"({kind.terminals[0]} + {kind.terminals[1]})"  # not a bare name: Dx(Ir) is a terminal
        nested = f"add({kind.terminals[0]}, {kind.terminals[1]})"
        for name in kind.functions:
            prim = primitives.PRIMITIVES[name]
            text = prim.text.format(*("0.5" if t == primitives.CONSTANT else image for t in prim.arg_types))
            expected = ", ".join("0.5" if t == primitives.CONSTANT else nested for t in prim.arg_types)
            assert str(tree_from_text(text, kind.name)) == f"{name}({expected})", text


@pytest.mark.parametrize(
    "text, expected",
    [
        ("|Ir - Ig|", "abs_sub(Ir, Ig)"),
        ("|(Ir - Ig)|", "abs(sub(Ir, Ig))"),
        ("||Ir| + |Ig||", "abs_add(abs(Ir), abs(Ig))"),
        ("Ir - Ig * Ib + Ir/2", "add(sub(Ir, mul(Ig, Ib)), half(Ir))"),
        ("(Ir + Ig)^2", "square(add(Ir, Ig))"),
        ("Dx(Dx(Ib))", "Dx(Dx_Ib)"),
        ("G1(Ir)", "G1_Ir"),
        ("exp(Ir, -0.5)", "exp_k(Ir, -0.5)"),
    ],
)
def test_text_parser_follows_the_templates(text, expected):
    assert str(tree_from_text(text, "EVO_O")) == expected


def test_hand_edited_json_loads_runs_and_changes_the_map(tmp_path, images):
    data = table7_dict()
    data["trees"]["EVO_C"][1][1][1][1][1][1] = "byopon"  # thresh(rgopon) -> thresh(byopon)
    (tmp_path / "edited.json").write_text(json.dumps(data))
    original, edited = load_program_file(TABLE7), load_program_file(tmp_path / "edited.json")
    assert "thresh(byopon)" in edited.program.text_lines()[1]
    a, b = detect(original.program, images[0]), detect(edited.program, images[0])
    assert not np.array_equal(a.saliency, b.saliency)


def test_hand_edited_text_form_loads_and_matches_the_same_json_edit(tmp_path, images):
    original = load_program_file(TABLE7)
    text = program_text(original.program, original.params).replace("thresh(rgopon)", "thresh(byopon)")
    (tmp_path / "edited.txt").write_text(text)
    data = table7_dict()
    data["trees"]["EVO_C"][1][1][1][1][1][1] = "byopon"
    by_text = load_program_file(tmp_path / "edited.txt").program
    assert by_text.key() == program_from_dict(data).program.key()
    assert not np.array_equal(detect(by_text, images[0]).saliency, detect(original.program, images[0]).saliency)


def _with_tree(kind, tree) -> str:
    data = table7_dict()
    data["trees"][kind] = tree
    return json.dumps(data)


def _deep(levels: int) -> list:
    tree = "Ir"
    for _ in range(levels):
        tree = ["abs", tree]
    return tree


BAD_JSON = {
    "unknown primitive": (_with_tree("EVO_O", ["blur", "Ir"]), "is not a function of EVO_O"),
    "function of another kind": (_with_tree("EVO_O", ["thresh", "Ir"]), "is not a function of EVO_O"),
    "unknown terminal": (_with_tree("EVO_C", "Ix"), "is not a terminal of EVO_C"),
    "wrong arity": (_with_tree("EVO_O", ["supr", "Ir"]), "takes 2 argument(s), got 1"),
    "number where an image goes": (_with_tree("EVO_O", ["abs", 0.5]), "expected an image"),
    "image where a constant goes": (_with_tree("EVO_C", ["exp_k", "Ir", "Ig"]), "expected a number"),
    "infinite constant": (_with_tree("EVO_C", ["exp_k", "Ir", 1e999]), "not a finite number"),
    "huge integer constant": (_with_tree("EVO_C", ["exp_k", "Ir", 10**400]), "not a finite number"),
    "boolean constant": (_with_tree("EVO_C", ["exp_k", "Ir", True]), "expected a number"),
    "tree nested too deeply": (_with_tree("EVO_O", _deep(100)), "nested deeper than 64"),
    "truncated": (TABLE7.read_text()[:120], "not valid JSON"),
    "not JSON": ("EVO_O = Ir\n", "not valid JSON"),
    "JSON nested too deeply": ("[" * 100000 + "]" * 100000, "nested too deeply"),
    "integer with too many digits": ('{"format": ' + "9" * 5000 + "}", "not valid JSON"),
    "future version": (json.dumps({**table7_dict(), "version": 99}), "newer brainprog"),
    "version not a number": (json.dumps({**table7_dict(), "version": "1"}), "invalid version"),
    "top level is a list": ("[1, 2, 3]", "not a brainprog program"),
    "missing tree": (json.dumps({**table7_dict(), "trees": {"EVO_O": "Ir"}}), "must map exactly"),
    "unknown key": (json.dumps({**table7_dict(), "extra": 1}), "unknown key"),
    "ads of the wrong type": (json.dumps({**table7_dict(), "ads": {"centres": [2.5]}}), "list of 1 to 16 integers"),
    "ads out of range": (json.dumps({**table7_dict(), "ads": {"levels": 10**9}}), "levels must be <= 16"),
    "ads invalid": (json.dumps({**table7_dict(), "ads": {"proto_threshold": 0}}), "proto_threshold"),
    "meta not an object": (json.dumps({**table7_dict(), "meta": []}), '"meta" must be an object'),
}


@pytest.mark.parametrize("case", sorted(BAD_JSON))
def test_bad_json_program_is_one_line_naming_file_and_problem(tmp_path, case):
    content, message = BAD_JSON[case]
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ProgramError) as caught:
        load_program_file(path)
    text = str(caught.value)
    assert text.startswith(str(path)) and message in text and "\n" not in text and len(text) < 400


BAD_TEXT = {
    "unknown function": ("EVO_O = blur(Ir)", 'unknown function "blur"'),
    "wrong arity": ("EVO_O = supr(Ir)", "supr takes 2 argument(s), got 1"),
    "python code": ("EVO_O = __import__('os').system('true')", "unexpected character"),
    "unknown name": ("EVO_O = __import__", "is not a terminal of EVO_O"),
    "missing tree": ("", "no line for EVO_C"),
    "duplicate": ("EVO_O = Ir", "a second EVO_O line"),
    "unbalanced": ("EVO_O = supr(Ir, Ig", "expected ')'"),
    "bad label": ("EVO_X = Ir", "expected 'KIND = tree'"),
    "bad ADS": ('ADS = {"levels": "nine"}', "levels must be an integer"),
    "nested too deeply": ("EVO_O = " + "(" * 200 + "Ir" + ")" * 200, "nested deeper than 64"),
}


@pytest.mark.parametrize("case", sorted(BAD_TEXT))
def test_bad_text_program_is_one_line_naming_file_and_problem(tmp_path, case):
    line, message = BAD_TEXT[case]
    lines = {"EVO_O": "EVO_O = Ir", "EVO_C": "EVO_C = Ir", "EVO_S": "EVO_S = Ir", "EFI": "EFI = CM_I"}
    label = line.split("=")[0].strip()
    if case == "missing tree":
        del lines["EVO_C"]
    elif case == "duplicate":
        lines["again"] = line
    else:
        lines[label if label in lines else "extra"] = line
    path = tmp_path / "bad.txt"
    path.write_text("\n".join(lines.values()) + "\n")
    with pytest.raises(ProgramError) as caught:
        load_program_file(path)
    text = str(caught.value)
    assert text.startswith(str(path)) and message in text and "\n" not in text


@pytest.mark.parametrize("suffix", [".json", ".txt"])
def test_unreadable_files_are_one_line_errors(tmp_path, suffix):
    cases = {
        "missing": None,
        "not UTF-8": b"\xff\xfe\x00garbage",
        "folder": "dir",
        "too large": b" " * (4 * 1024 * 1024 + 1),
    }
    for what, content in cases.items():
        path = tmp_path / f"{what}{suffix}"
        if content == "dir":
            path.mkdir()
        elif content is not None:
            path.write_bytes(content)
        with pytest.raises(ProgramError, match=r"^" + str(tmp_path)):
            load_program_file(path)


def test_loader_never_runs_code_from_a_file(tmp_path):
    sentinel = tmp_path / "PWNED"
    payload = f"__import__('os').system('touch {sentinel}')"
    attempts = {
        "p.json": _with_tree("EVO_O", payload),
        "q.json": _with_tree("EVO_O", [payload, "Ir"]),
        "r.json": json.dumps({**table7_dict(), "format": payload}),
        "s.txt": f"EVO_O = {payload}\n",
        "t.txt": "import os\nos.system('touch PWNED')\n",
        "u.json": pickle.dumps({"format": "brainprog-program"}).decode("latin-1"),
    }
    for name, content in attempts.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(ProgramError), no_code_execution():
            load_program_file(tmp_path / name)
    assert not sentinel.exists()


# --- fuzzing ----------------------------------------------------------------------

NAMES = (
    sorted(primitives.PRIMITIVES)
    + sorted(primitives.TERMINALS)[:20]
    + ["format", "version", "trees", "ads", "meta", "brainprog-program", *KIND_NAMES, "__import__", "eval"]
)
json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=True)
    | st.text(max_size=8)
    | st.sampled_from(NAMES),
    lambda children: (
        st.lists(children, max_size=4)
        | st.dictionaries(st.sampled_from(NAMES) | st.text(max_size=4), children, max_size=4)
    ),
    max_leaves=25,
)


def _only_value_errors(data) -> None:
    """``data`` loads as a program of four trees, or fails with a one-line ValueError."""
    try:
        with no_code_execution():
            loaded = program_from_dict(data)
    except ValueError as exc:
        assert "\n" not in str(exc)
    else:
        assert len(loaded.program.trees) == 4


@FUZZ
@given(data=json_values)
def test_fuzz_arbitrary_json_values(data):
    _only_value_errors(data)
    _only_value_errors({"format": "brainprog-program", "version": 1, "trees": data})
    _only_value_errors({"format": "brainprog-program", "version": 1, "ads": data, "trees": table7_dict()["trees"]})


def _positions(tree, path=()):
    """Every (path) into a nested tree, the root included."""
    yield path
    if isinstance(tree, list):
        for index in range(len(tree)):
            yield from _positions(tree[index], path + (index,))


def _replace(tree, path, value):
    if not path:
        return value
    copy = list(tree)
    copy[path[0]] = _replace(copy[path[0]], path[1:], value)
    return copy


@FUZZ
@given(
    kind=st.sampled_from(KIND_NAMES),
    pick=st.integers(0, 10**6),
    value=json_values,
    top=st.sampled_from(["format", "version", "trees", "ads", "meta", None]),
)
def test_fuzz_mutations_of_a_valid_program(kind, pick, value, top):
    data = table7_dict()
    positions = list(_positions(data["trees"][kind]))
    data["trees"][kind] = _replace(data["trees"][kind], positions[pick % len(positions)], value)
    _only_value_errors(data)
    if top is not None:
        _only_value_errors({**table7_dict(), top: value})


@FUZZ
@given(
    content=st.binary(max_size=200) | st.text(max_size=200).map(str.encode), suffix=st.sampled_from([".json", ".txt"])
)
def test_fuzz_random_file_contents(tmp_path, content, suffix):
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(content)
    with pytest.raises(ProgramError) as caught, no_code_execution():
        load_program_file(path)
    assert "\n" not in str(caught.value)


TABLE7_TEXT = program_text(load_program_file(TABLE7).program)


@FUZZ
@given(
    start=st.integers(0, len(TABLE7_TEXT)),
    length=st.integers(0, 12),
    insert=st.text(alphabet="()|,+-*/^ 0.5xIrgbCM_OSDeptn#=\n[]", max_size=6),
)
def test_fuzz_edits_of_the_text_form(tmp_path, start, length, insert):
    path = tmp_path / "edited.txt"
    path.write_text(TABLE7_TEXT[:start] + insert + TABLE7_TEXT[start + length :])
    try:
        with no_code_execution():
            loaded = load_program_file(path)
    except ProgramError as exc:
        assert "\n" not in str(exc)
    else:
        assert len(loaded.program.trees) == 4


def test_program_to_dict_is_plain_json():
    program = random_program(np.random.default_rng(3), 2, 4)
    data = program_to_dict(program, meta={"f": np.float64(0.5)})
    assert program_from_dict(json.loads(json.dumps(data, default=float))).program.key() == program.key()
    assert program_from_text(program_text(program)).program.text_lines() == program.text_lines()
