"""The centre prior CP: an optional EFI terminal, offered by gp.centre_prior, in every program form."""

import importlib.util
import json

import numpy as np
import pytest

from brainprog.ads import skeleton
from brainprog.ads.saliency import StreamParams
from brainprog.datasets.readers import read_rgb
from brainprog.errors import ConfigError
from brainprog.evolution.engine import initial_programs, offered_terminals
from brainprog.evolution.settings import GPConfig
from brainprog.evolution.variation import mutate_point, random_program
from brainprog.metrics import f_measure
from brainprog.paths import experiments_dir
from brainprog.programs.export import export_program
from brainprog.programs.files import load_program_file
from brainprog.programs.json_form import program_from_dict, program_to_dict
from brainprog.programs.run import detect
from brainprog.protocol.baselines import central_ellipse
from brainprog.protocol.config import config_from_dict, load_config

PROGRAM = {
    "format": "brainprog-program",
    "version": 1,
    "trees": {"EVO_O": "Ir", "EVO_C": ["sqrt", "Ic"], "EVO_S": "Ib", "EFI": ["mul", "CM_C", ["supr", "CP", "CM_I"]]},
}


def reads_prior(programs) -> bool:
    return any(node.name == "CP" for p in programs for node in p.tree("EFI"))


@pytest.fixture(scope="module")
def horse(sample_dir):
    return read_rgb(sample_dir / "weizmann_horse" / "images" / "horse001.jpg")


@pytest.mark.parametrize("shape", [(30, 40), (15, 20), (1, 1), (2, 7)])
def test_the_prior_peaks_at_the_centre_and_its_region_is_the_central_ellipse(shape):
    prior = skeleton.centre_prior(shape)
    assert prior.shape == shape and prior.dtype == np.float32 and not prior.flags.writeable
    assert 0.0 < prior.min() <= prior.max() <= 1.0
    np.testing.assert_array_equal(prior, prior[::-1, ::-1])
    if min(shape) >= 15:
        region = prior >= 0.3 * prior.max()
        assert f_measure(region, central_ellipse(shape).astype(bool))[0] > 0.9
        assert not region[0].any() and not region[:, 0].any()


def test_level_shape_is_the_pyramid_level_the_maps_live_at():
    image = np.zeros((121, 163), np.float32)
    pyramid = skeleton.gaussian_pyramid(image, 9)
    assert [skeleton.level_shape(image.shape, level, 9) for level in range(9)] == [p.shape for p in pyramid]


def test_cp_is_offered_only_when_the_config_asks():
    rng = np.random.default_rng(3)
    plain, prior = GPConfig(), GPConfig(centre_prior=True)
    assert offered_terminals(plain, taught=False) == ()
    assert offered_terminals(prior, taught=True) == ("Iap", "CP")
    assert not reads_prior(initial_programs(plain, rng, offered=offered_terminals(plain, taught=False)))
    assert reads_prior(initial_programs(prior, rng, offered=offered_terminals(prior, taught=False)))
    program = random_program(rng, 1, 3)
    assert not reads_prior(mutate_point(program, rng) for _ in range(2000))
    assert reads_prior(mutate_point(program, rng, offered=("CP",)) for _ in range(2000))


def test_default_primitive_sets_are_unchanged_by_the_option():
    first = [p.key() for p in initial_programs(GPConfig(), np.random.default_rng(8))]
    again = [p.key() for p in initial_programs(GPConfig(centre_prior=False), np.random.default_rng(8))]
    assert first == again


def test_a_program_of_the_prior_alone_finds_the_central_ellipse(horse):
    program = program_from_dict({**PROGRAM, "trees": {**PROGRAM["trees"], "EFI": "CP"}}).program
    detection = detect(program, horse)
    assert detection.conspicuity == {}
    assert abs(detection.peak[0] - horse.shape[1] / 2) <= 4 and abs(detection.peak[1] - horse.shape[0] / 2) <= 4
    assert f_measure(detection.proto_object, central_ellipse(horse.shape[:2]).astype(bool))[0] > 0.9


def test_a_program_reading_cp_round_trips_and_exports(tmp_path, horse):
    program = program_from_dict(PROGRAM).program
    assert program_from_dict(program_to_dict(program)).program.key() == program.key()
    params = StreamParams(levels=7, centres=(1, 3), deltas=(2,), cm_level=1)
    for form, suffix in (("text", "txt"), ("json", "json")):
        loaded = load_program_file(export_program(program, params, form, tmp_path / f"p.{suffix}"))
        assert loaded.program.key() == program.key()
    path = export_program(program, params, "python", tmp_path / "p.py")
    assert "CP" in path.read_text().split("# ---- the program ----")[1]
    spec = importlib.util.spec_from_file_location("exported_cp", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    expected = detect(program, horse, params)
    np.testing.assert_array_equal(module.saliency_map(horse), expected.saliency)
    np.testing.assert_array_equal(module.proto_object(horse), expected.proto_object)


def test_cp_in_another_tree_kind_is_refused_naming_it(tmp_path):
    bad = {**PROGRAM, "trees": {**PROGRAM["trees"], "EVO_O": ["Dx", "CP"]}}
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(Exception, match="CP"):
        load_program_file(tmp_path / "bad.json")


def test_the_option_is_a_strict_boolean():
    config = load_config(experiments_dir() / "horse_5fold_prior.toml")
    assert config.gp.centre_prior
    data = config.as_dict()
    data["gp"]["centre_prior"] = "yes"
    with pytest.raises(ConfigError, match="centre_prior"):
        config_from_dict(data)
