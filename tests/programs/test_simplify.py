"""Every simplification rule is proved by equal interpreter outputs on real images."""

import numpy as np
import pytest

from brainprog import paths
from brainprog.ads import skeleton
from brainprog.ads.saliency import ImageTerminals
from brainprog.datasets.readers import read_rgb
from brainprog.evolution.variation import generate_tree, random_program
from brainprog.programs.files import load_program_file
from brainprog.programs.json_form import tree_from_nested, tree_to_nested
from brainprog.programs.run import detect
from brainprog.programs.simplify import RULES, nonnegative, simplify
from brainprog.programs.trees import KIND_NAMES, Program, evaluate_tree

TABLE7 = paths.builtin_program("table7")
RULE_NAMES = [rule.name for rule in RULES]
PATTERNS = [  # (kind, pattern with X and Y standing for random subtrees, the rule it exercises)
    ("EVO_O", ["abs", ["abs", "X"]], 0),
    ("EVO_O", ["abs", ["sqrt", "X"]], 0),
    ("EVO_O", ["abs", ["square", "X"]], 0),
    ("EVO_O", ["abs", ["exp_k", "X", 0.7]], 0),
    ("EVO_O", ["abs", ["abs_add", "X", "Y"]], 0),
    ("EVO_O", ["abs", ["abs_sub", "X", "Y"]], 0),
    ("EVO_O", ["abs", ["supr", ["abs", "X"], "Y"]], 0),
    ("EVO_O", ["abs", ["supr", "X", ["sqrt", "Y"]]], 0),
    ("EVO_O", ["abs", ["add", ["square", "X"], "Ir"]], 0),
    ("EVO_O", ["abs", ["mul", ["abs", "X"], "Iv"]], 0),
    ("EVO_O", ["abs", ["div", ["sqrt", "X"], ["abs", "Y"]]], 0),
    ("EVO_O", ["abs", ["half", ["abs", "X"]]], 0),
    ("EVO_O", ["abs", "Ih"], 0),
    ("EFI", ["abs", "CM_C"], 0),
    ("EFI", ["abs", ["add", "CM_I", ["abs", "X"]]], 0),
    ("EVO_O", ["sqrt", ["abs", "X"]], 1),
    ("EVO_O", ["log2", ["abs", "X"]], 1),
    ("EVO_O", ["square", ["abs", "X"]], 1),
    ("EFI", ["log2", ["abs", "X"]], 1),
    ("EVO_O", ["supr", "X", "X"], 2),
    ("EFI", ["supr", "X", "X"], 2),
    ("EVO_S", ["round", ["floor", "X"]], 3),
    ("EVO_S", ["ceil", ["round", "X"]], 3),
    ("EVO_S", ["floor", ["ceil", "X"]], 3),
    ("EVO_S", ["round", ["perim", "X"]], 3),
    ("EVO_S", ["ceil", ["skeleton", "X"]], 3),
    ("EVO_S", ["open", ["open", "X"]], 4),
    ("EVO_S", ["close", ["close", "X"]], 4),
    ("EVO_C", ["exp_k", "X", 1.0], 5),
]


@pytest.fixture(scope="module")
def environments(sample_dir, efi_terminals):
    """Per real image: the colour terminals, and EFI terminals from conspicuity maps of real channels."""
    folder = sample_dir / "weizmann_horse" / "images"
    found = []
    for path in sorted(folder.iterdir())[::6]:
        terminals = ImageTerminals(read_rgb(path))
        maps = {
            cm: skeleton.conspicuity(terminals[channel])
            for cm, channel in (("CM_I", "VM_I"), ("CM_O", "Dx_Iv"), ("CM_C", "rgopon"), ("CM_S", "G2_Is"))
        }
        found.append((terminals, efi_terminals(maps)))
    return found


def _run(tree, kind, environment):
    terminals, integration = environment
    return evaluate_tree(tree, integration if kind == "EFI" else terminals)


def _fill(pattern, x, y):
    if pattern == "X":
        return x
    if pattern == "Y":
        return y
    return [_fill(p, x, y) for p in pattern] if isinstance(pattern, list) else pattern


def _program_with(kind, tree) -> Program:
    trees = [tree_from_nested("CM_I" if k == "EFI" else "Ir", k) for k in KIND_NAMES]
    trees[KIND_NAMES.index(kind)] = tree
    return Program(trees)


@pytest.mark.parametrize("kind, pattern, rule", PATTERNS)
def test_each_rule_keeps_the_tree_output_exactly(kind, pattern, rule, environments):
    rng = np.random.default_rng(len(str(pattern)))
    applied = set()
    for _ in range(8):
        x, y = (tree_to_nested(generate_tree(kind, rng, 0, 3, "grow")) for _ in range(2))
        before = tree_from_nested(_fill(pattern, x, y), kind)
        result = simplify(_program_with(kind, before), dead_trees=False)
        applied |= {r.what for r in result.removals}
        after = result.program.tree(kind)
        assert len(after) < len(before)
        for environment in environments:
            np.testing.assert_array_equal(_run(after, kind, environment), _run(before, kind, environment))
    assert RULE_NAMES[rule] in applied


def test_nonnegativity_analysis_holds_on_real_images(environments):
    rng = np.random.default_rng(9)
    checked = 0
    for _ in range(300):
        kind = ("EVO_O", "EFI")[int(rng.integers(2))]
        tree = generate_tree(kind, rng, 0, 4, "grow")
        if nonnegative(tree_to_nested(tree)):
            checked += 1
            for environment in environments:
                assert float(_run(tree, kind, environment).min()) >= 0.0, str(tree)
    assert checked > 50


def test_simplified_random_programs_detect_identically(environments, sample_dir):
    rng = np.random.default_rng(77)
    images = [read_rgb(p) for p in sorted((sample_dir / "weizmann_horse" / "images").iterdir())[::10]]
    removed = 0
    for index in range(60):
        program = random_program(rng, 2, 7)
        result = simplify(program)
        removed += result.nodes_removed()
        rgb = images[index % len(images)]
        before, after = detect(program, rgb), detect(result.program, rgb)
        np.testing.assert_array_equal(after.saliency, before.saliency)
        np.testing.assert_array_equal(after.proto_object, before.proto_object)
        assert sum(map(len, result.program.trees)) == sum(map(len, program.trees)) - result.nodes_removed()
    assert removed > 0


def test_dead_trees_of_table7_are_replaced_and_reported(environments, sample_dir):
    program = load_program_file(TABLE7).program
    result = simplify(program)
    assert [str(t) for t in result.program.trees[::2]] == ["Ir", "Ir"]
    assert result.lines() == [
        "EVO_O: unused tree (the EFI does not read CM_O), 3 node(s) removed",
        "EVO_S: unused tree (the EFI does not read CM_S), 6 node(s) removed",
    ]
    assert "[unused]" in result.program.text_lines()[0]
    rgb = read_rgb(sample_dir / "weizmann_horse" / "images" / "horse001.jpg")
    np.testing.assert_array_equal(detect(result.program, rgb).saliency, detect(program, rgb).saliency)
    assert simplify(program, dead_trees=False).removals == []


def test_rules_that_do_not_hold_are_not_applied():
    for kind, nested in [
        ("EVO_C", ["thresh", ["thresh", "Ir"]]),
        ("EVO_C", ["complement", ["complement", "Ir"]]),
        ("EVO_O", ["abs", ["sub", "Ir", "Ig"]]),
        ("EVO_O", ["abs", "Dx_Ir"]),
        ("EVO_C", ["exp_k", "Ir", 0.99]),
    ]:
        assert simplify(_program_with(kind, tree_from_nested(nested, kind)), dead_trees=False).removals == []
