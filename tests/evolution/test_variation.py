"""Property tests: every generated or varied tree is well typed and within depth limits."""

import numpy as np
from deap import gp
from hypothesis import given, settings
from hypothesis import strategies as st

from brainprog.evolution.variation import (
    crossover_chromosome,
    crossover_subtree,
    generate_tree,
    mutate_point,
    mutate_subtree,
    mutate_tree,
    random_program,
)
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.trees import KIND_NAMES, Constant, Image, Program, primitive_set

seeds = st.integers(0, 2**32 - 1)


def assert_well_typed(tree, kind_name):
    """Walk the prefix list: each node's return type must equal the type its parent expects."""
    pset = primitive_set(kind_name)
    expected = [Image]
    for node in tree:
        assert expected, f"{kind_name}: extra nodes after a complete tree"
        want = expected.pop()
        assert node.ret is want, f"{kind_name}: {node.name} returns {node.ret.__name__}, expected {want.__name__}"
        if isinstance(node, gp.Terminal):
            assert node.ret is Constant or node.name in pset.mapping
        else:
            assert pset.mapping[node.name] is node
            expected.extend(reversed(node.args))
    assert not expected, f"{kind_name}: incomplete tree"


def assert_program_ok(program: Program, max_depth: int):
    for kind, tree in zip(KIND_NAMES, program.trees):
        assert_well_typed(tree, kind)
        assert tree.height <= max_depth


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(0, 3), st.integers(0, 4), st.sampled_from(["full", "grow"]))
def test_generated_trees_are_well_typed_and_within_depth(seed, low, extra, method):
    rng = np.random.default_rng(seed)
    for kind in KIND_NAMES:
        tree = generate_tree(kind, rng, low, low + extra, method)
        assert_well_typed(tree, kind)
        assert tree.height <= low + extra
        if method == "full":
            assert tree.height >= low


@settings(max_examples=60, deadline=None)
@given(seeds)
def test_variation_operators_keep_types_and_bounds(seed):
    rng = np.random.default_rng(seed)
    a, b = random_program(rng, 1, 4), random_program(rng, 1, 4)
    for child in crossover_chromosome(a, b, rng) + crossover_subtree(a, b, rng):
        assert_program_ok(child, 8)
    assert_program_ok(mutate_tree(a, rng, 1, 4), 4 + 4)
    assert_program_ok(mutate_subtree(a, rng, 3), 4 + 3)
    assert_program_ok(mutate_point(a, rng), 4)


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_random_programs_round_trip_through_json(seed):
    program = random_program(np.random.default_rng(seed), 0, 5)
    again = program_from_dict(program_to_dict(program)).program
    assert again.key() == program.key()


def test_point_mutation_preserves_signature():
    rng = np.random.default_rng(3)
    program = random_program(rng, 2, 4)
    for _ in range(50):
        mutated = mutate_point(program, rng)
        assert [len(t) for t in mutated.trees] == [len(t) for t in program.trees]
        assert_program_ok(mutated, 4)


def test_constant_only_type_never_breaks_generation():
    """DEAP's genFull raises IndexError when a type has terminals but no primitives; ours must not."""
    rng = np.random.default_rng(0)
    trees = [generate_tree("EVO_C", rng, 5, 6, "full") for _ in range(30)]
    assert any(any(n.ret is Constant for n in t) for t in trees)
