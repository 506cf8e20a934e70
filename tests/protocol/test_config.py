"""Strict experiment configs: unknown keys, wrong types and bad values are one-line errors."""

import pytest

from brainprog.cli import main
from brainprog.errors import ConfigError
from brainprog.paths import demo_config, experiments_dir, sample_dir
from brainprog.protocol.config import RunConfig, load_config


@pytest.mark.parametrize("name", ["horse_5fold.toml", "davis_frames.toml"])
def test_checkout_experiments_load(name):
    config = load_config(experiments_dir() / name)
    assert isinstance(config, RunConfig) and config.seed is not None


def test_the_demo_config_reads_the_sample_next_to_it():
    config = load_config(demo_config())
    assert config.data.resolved_path() == sample_dir() / "weizmann_horse"


def test_a_relative_data_path_resolves_against_the_config_file(tmp_path, monkeypatch):
    (tmp_path / "configs").mkdir()
    path = _write(tmp_path / "configs", "[data]\npath = '../horses'\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert load_config(path).data.resolved_path() == tmp_path / "horses"


def test_a_config_without_data_path_is_refused_when_run(tmp_path, capsys):
    path = _write(tmp_path, "name = 'empty'\n")
    assert main(["evolve", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "data.path is not set" in capsys.readouterr().err


def _write(tmp_path, text, suffix=".toml"):
    path = tmp_path / f"exp{suffix}"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, message",
    [
        ("[gp]\npopulaton = 3\n", "unknown key 'gp.populaton'"),
        ("colour = 1\n", "unknown key 'colour'"),
        ("[gp]\npopulation = 'many'\n", "gp.population must be int"),
        ("[gp]\npopulation = 1\n", "gp.population must be >= 2"),
        ("[gp]\ncrossover_rate = 1.5\n", "gp.crossover_rate must lie in [0, 1]"),
        ("[gp]\nmax_depth = 5\n", "dynamic_max_depth"),
        ("[data]\nresolution = [10]\n", "data.resolution"),
        ("[data]\nkind = 'movie'\n", "data.kind must be one of"),
        ("[ads]\nproto_threshold = 2.0\n", "proto_threshold must lie in (0, 1]"),
        ("[ads]\nsmoothing = 2\n", "unknown key 'ads.smoothing'"),
        ("gp = 3\n", "gp: expected a table"),
        ("[gp\n", "malformed config"),
    ],
)
def test_bad_configs_name_the_file_and_the_key(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value).startswith(str(path)) and message in str(info.value)
    assert "\n" not in str(info.value)


def test_yaml_configs_are_equally_strict(tmp_path):
    good = load_config(_write(tmp_path, "name: y\ndata:\n  path: horses\ngp:\n  population: 12\n", ".yaml"))
    assert good.gp.population == 12
    with pytest.raises(ConfigError, match="unknown key 'gp.pop'"):
        load_config(_write(tmp_path, "gp:\n  pop: 12\n", ".yml"))


def test_missing_config_file(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.toml")


def test_cli_reports_config_errors_in_one_line_with_exit_2(tmp_path, capsys):
    path = _write(tmp_path, "[gp]\ngenerations = -1\n")
    assert main(["evolve", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(path) in err and "gp.generations" in err


def test_the_pixel_classifier_is_trained_where_set_or_where_the_evolution_dwarfs_it():
    from brainprog.protocol.config import PIXEL_CLASSIFIER_PROGRAMS, config_from_dict

    small = {"protocol": {"runs_per_fold": 1}, "gp": {"population": 30, "generations": 15}}
    assert config_from_dict(small).programs_per_fold() == 480 and not config_from_dict(small).pixel_classifier()
    assert config_from_dict(small | {"protocol": {"runs_per_fold": 1, "pixel_classifier": True}}).pixel_classifier()
    default = config_from_dict({})
    assert default.programs_per_fold() == 6 * 30 * 31 >= PIXEL_CLASSIFIER_PROGRAMS and default.pixel_classifier()
    islands = config_from_dict({"gp": {"islands": 2}, "protocol": {"pixel_classifier": False}})
    assert islands.programs_per_fold() == 2 * default.programs_per_fold() and not islands.pixel_classifier()
    with pytest.raises(ConfigError, match="protocol.pixel_classifier must be bool, got 'yes'"):
        config_from_dict({"protocol": {"pixel_classifier": "yes"}})


def test_resolved_config_round_trips():
    from brainprog.protocol.config import config_from_dict

    config = load_config(experiments_dir() / "horse_5fold.toml")
    assert config_from_dict(config.as_dict()) == config


def test_a_config_file_without_data_path_is_named_and_leaves_no_folder(tmp_path, capsys):
    path = _write(tmp_path, "name = 'empty'\n")
    assert main(["evolve", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "data.path is not set" in err and not (tmp_path / "out").exists()
