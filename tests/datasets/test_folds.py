"""Deterministic, balanced, grouped k-fold splits and their CSV files."""

import re
from collections import Counter

import cv2
import numpy as np
import pytest

from brainprog.datasets.folds import (
    assign_folds,
    folds_for,
    read_folds_csv,
    read_split_file,
    split_folds,
    train_test,
    write_folds_csv,
    write_split_file,
)
from brainprog.datasets.images import ImageSet
from brainprog.errors import ConfigError, DataError
from brainprog.paths import checkout_root
from brainprog.protocol.chain import load_chain_config
from brainprog.protocol.config import load_config, read_config_data
from brainprog.protocol.experiment import open_dataset

KEYS = [f"item{i:02d}" for i in range(23)]
# Groups of uneven size, like video sequences of different lengths.
GROUPS = {key: f"g{i % 7 if i < 14 else i % 3}" for i, key in enumerate(KEYS)}


def test_folds_are_deterministic_and_seeded():
    assert assign_folds(KEYS, seed=3) == assign_folds(list(reversed(KEYS)), seed=3)
    assert assign_folds(KEYS, seed=3) != assign_folds(KEYS, seed=4)


def test_folds_are_balanced():
    sizes = Counter(assign_folds(KEYS, k=5).values())
    assert sorted(sizes) == [0, 1, 2, 3, 4]
    assert max(sizes.values()) - min(sizes.values()) <= 1


def test_grouped_folds_keep_groups_together():
    mapping = assign_folds(KEYS, k=3, seed=1, groups=GROUPS)
    folds_of_group = {}
    for key, fold in mapping.items():
        folds_of_group.setdefault(GROUPS[key], set()).add(fold)
    assert all(len(folds) == 1 for folds in folds_of_group.values())
    sizes = Counter(mapping.values())
    assert sorted(sizes) == [0, 1, 2] and max(sizes.values()) - min(sizes.values()) <= 3


def test_singleton_groups_equal_ungrouped():
    assert assign_folds(KEYS, groups={k: k for k in KEYS}) == assign_folds(KEYS)


@pytest.mark.parametrize("k", [1, 0, 2.5])
def test_k_must_be_at_least_two(k):
    with pytest.raises(ConfigError, match="at least 2"):
        assign_folds(KEYS, k=k)


def test_k_larger_than_items_or_groups():
    with pytest.raises(DataError, match="cannot make 5 folds from 4 items"):
        assign_folds(KEYS[:4], k=5)
    with pytest.raises(DataError, match="cannot make 5 folds from 3 groups"):
        assign_folds(KEYS[:6], k=5, groups={key: str(i % 3) for i, key in enumerate(KEYS[:6])})


def test_duplicate_keys_and_missing_group():
    with pytest.raises(DataError, match="not unique"):
        assign_folds(["a", "a", "b"], k=2)
    with pytest.raises(DataError, match="'b' has no group"):
        assign_folds(["a", "b"], k=2, groups={"a": "x"})


def test_train_test():
    mapping = assign_folds(KEYS, k=5)
    train, test = train_test(mapping, 2)
    assert sorted(train + test) == KEYS and set(train).isdisjoint(test)
    assert all(mapping[key] == 2 for key in test)
    with pytest.raises(ConfigError, match="test fold 5 does not exist"):
        train_test(mapping, 5)


def test_csv_round_trip(tmp_path):
    mapping = assign_folds(KEYS, k=4, groups=GROUPS)
    path = write_folds_csv(tmp_path / "sub" / "folds.csv", mapping, GROUPS)
    assert path.read_text().splitlines()[0] == "item,group,fold"
    assert read_folds_csv(path) == (mapping, GROUPS)


def test_csv_round_trip_without_groups(tmp_path):
    mapping = assign_folds(KEYS)
    assert read_folds_csv(write_folds_csv(tmp_path / "f.csv", mapping)) == (mapping, {key: key for key in KEYS})


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "expected the header item,group,fold, found nothing"),
        ("item,fold\na,0\n", "expected the header item,group,fold, found item,fold"),
        ("item,group,fold\n", "no rows"),
        ("item,group,fold\na,a,0\nb,b\n", "line 3 has 2 fields"),
        ("item,group,fold\na,a,one\n", "line 2: fold 'one' is not a non-negative integer"),
        ("item,group,fold\na,a,-1\n", "fold '-1' is not a non-negative integer"),
        ("item,group,fold\na,a,0\na,a,0\n", "line 3: item 'a' appears twice"),
        ("item,group,fold\na,g,0\nb,g,1\n", "group 'g' is in folds 0 and 1"),
        ("item,group,fold\n,g,1\n", "empty item or group"),
        ('item,group,fold\n"a,a,0\n', "malformed CSV"),
    ],
)
def test_malformed_csv(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=message) as info:
        read_folds_csv(path)
    assert str(info.value).startswith(f"{path}: ")


def test_missing_csv(tmp_path):
    with pytest.raises(DataError, match="folds file not found"):
        read_folds_csv(tmp_path / "none.csv")


def make_set(root, n=6):
    (root / "images").mkdir(parents=True)
    (root / "masks").mkdir()
    for i in range(n):
        cv2.imwrite(str(root / "images" / f"s{i}.png"), np.zeros((4, 4, 3), np.uint8))
        cv2.imwrite(str(root / "masks" / f"s{i}.png"), np.full((4, 4), 255, np.uint8))
    return ImageSet.open(root)


def test_folds_for_writes_then_reads_cache(tmp_path):
    image_set = make_set(tmp_path / "set")
    cache = tmp_path / "results"
    mapping = folds_for(image_set, k=3, seed=0, path=cache / "folds.csv")
    path = cache / "folds.csv"
    assert read_folds_csv(path)[0] == mapping
    edited = {stem: (fold + 1) % 3 for stem, fold in mapping.items()}
    write_folds_csv(path, edited)
    assert folds_for(image_set, k=3, seed=0, path=cache / "folds.csv") == edited


def test_folds_for_rewrites_a_stale_cache(tmp_path):
    cache = tmp_path / "results"
    folds_for(make_set(tmp_path / "small", n=4), k=3, seed=0, path=cache / "folds.csv")
    bigger = make_set(tmp_path / "big", n=6)
    with pytest.warns(UserWarning, match="does not match"):
        mapping = folds_for(bigger, k=3, seed=0, path=cache / "folds.csv")
    assert sorted(mapping) == bigger.stems
    assert read_folds_csv(cache / "folds.csv")[0] == mapping


def test_folds_for_refuses_a_malformed_cache(tmp_path):
    cache = tmp_path / "results"
    cache.mkdir()
    (cache / "folds.csv").write_text("garbage\n")
    with pytest.raises(DataError, match="expected the header"):
        folds_for(make_set(tmp_path / "set"), k=5, seed=0, path=cache / "folds.csv")
    assert (cache / "folds.csv").read_text() == "garbage\n"


def test_folds_for_video_frames_groups_sequences(sample_dir, tmp_path):
    frames = ImageSet.open_frames(sample_dir)
    with pytest.raises(DataError, match="cannot make 2 folds from 1 groups"):
        folds_for(frames, k=2, seed=0, path=tmp_path / "folds.csv")


def test_shared_davis_folds_keep_sequences_together(shared_data):
    frames = ImageSet.open_frames(shared_data / "videos")
    mapping = assign_folds(frames.stems, k=5, seed=0, groups=frames.groups)
    folds_of_seq = {}
    for item in frames:
        folds_of_seq.setdefault(item.group, set()).add(mapping[item.stem])
    assert all(len(folds) == 1 for folds in folds_of_seq.values())
    sizes = Counter(mapping.values())
    assert max(sizes.values()) - min(sizes.values()) < 104  # below the largest sequence


# --- split files: the fold of each group, given instead of the seed ---------------------------------


def test_a_split_file_round_trips_and_gives_the_items_their_groups_fold(tmp_path):
    image_set = make_set(tmp_path / "set")
    seeded = assign_folds(image_set.stems, k=3, seed=5, groups=image_set.groups)
    path = write_split_file(tmp_path / "split.csv", seeded, image_set.groups)
    assert path.read_text().splitlines()[0] == "group,fold"
    assert split_folds(image_set, path, k=3) == seeded
    assert folds_for(image_set, k=3, seed=0, path=tmp_path / "out" / "folds.csv", split=path) == seeded
    assert read_folds_csv(tmp_path / "out" / "folds.csv")[0] == seeded


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("item,fold\ns0,0\n", "expected the header group,fold"),
        ("group,fold\ns0,0,1\n", "line 2 has 3 fields"),
        ("group,fold\ns0,x\n", "line 2: fold 'x' is not a non-negative integer"),
        ("group,fold\ns0,0\ns0,1\n", "line 3: group 's0' appears twice"),
        ("group,fold\n", "split file has no rows"),
        ("group,fold\ns0,0\ns1,1\n", "no fold for 4 of the groups"),
        ("group,fold\n" + "".join(f"s{i},{i % 3}\n" for i in range(7)), "1 groups that"),
        ("group,fold\n" + "".join(f"s{i},{i % 2}\n" for i in range(6)), "folds [0, 1], but data.folds = 3"),
    ],
)
def test_a_split_file_that_does_not_fit_the_data_is_one_line(tmp_path, text, needle):
    (tmp_path / "split.csv").write_text(text)
    with pytest.raises(DataError, match=re.escape(needle)) as caught:
        split_folds(make_set(tmp_path / "set"), tmp_path / "split.csv", k=3)
    assert str(tmp_path / "split.csv") in str(caught.value) and "\n" not in str(caught.value)


def test_a_folder_holding_another_split_is_refused(tmp_path):
    image_set = make_set(tmp_path / "set")
    folds_for(image_set, k=3, seed=0, path=tmp_path / "folds.csv")
    other = assign_folds(image_set.stems, k=3, seed=9, groups=image_set.groups)
    split = write_split_file(tmp_path / "split.csv", other, image_set.groups)
    assert other != read_folds_csv(tmp_path / "folds.csv")[0]
    with pytest.raises(DataError, match="holds another split than"):
        folds_for(image_set, k=3, seed=0, path=tmp_path / "folds.csv", split=split)


def _run_config(path):
    """The experiment of a config file (a chain's too)."""
    if "chain" in read_config_data(path):
        return load_chain_config(path)[0]
    return load_config(path)


def _configs_with_a_split():
    for path in sorted((checkout_root() / "experiments").glob("*.toml")):
        if "folds_file" in read_config_data(path).get("data", {}):
            yield path


def test_every_protocol_with_checked_in_results_names_its_split(checked_in_results):
    named = {path.stem for path in _configs_with_a_split()}
    results = checkout_root() / "results"
    protocols = {p.parent.name for p in results.glob("*/folds.csv")} | {
        p.parent.parent.name for p in results.glob("*/default/folds.csv")
    }
    assert protocols & checked_in_results - {"kartezio"} <= named


@pytest.mark.parametrize("config", list(_configs_with_a_split()), ids=lambda p: p.stem)
def test_a_split_file_gives_the_checked_in_folds_bit_for_bit(config):
    """The folds a config's split file gives are the folds its checked-in results were made on."""
    split = read_split_file(_run_config(config).data.resolved_folds_file())
    results = checkout_root() / "results" / config.stem
    for recorded in sorted(results.glob("folds.csv")) + sorted(results.glob("*/folds.csv")):
        mapping, groups = read_folds_csv(recorded)
        assert set(split) == set(groups.values())
        assert {item: split[groups[item]] for item in mapping} == mapping, recorded


@pytest.mark.parametrize("config", list(_configs_with_a_split()), ids=lambda p: p.stem)
def test_a_split_file_is_the_seeded_split_it_replaces(config, shared_data):
    """Loading the split file gives the very folds the config's seed gives, on the data itself."""
    run_config = _run_config(config)
    dataset = open_dataset(run_config)
    seeded = assign_folds(dataset.stems, k=run_config.data.folds, seed=run_config.data.fold_seed, groups=dataset.groups)
    assert split_folds(dataset, run_config.data.resolved_folds_file(), k=run_config.data.folds) == seeded


def test_evolve_with_a_split_of_other_data_is_one_line_and_writes_no_file(
    tmp_path, sample_dir, run_cli, expect_one_line
):
    config = tmp_path / "c.toml"
    split = checkout_root() / "data" / "annotations" / "folds" / "davis_frames.csv"
    config.write_text(
        f'name = "c"\nseed = 1\n[data]\npath = "{sample_dir / "weizmann_horse"}"\nfolds_file = "{split}"\n'
    )
    expect_one_line(
        run_cli("evolve", config, "--out", tmp_path / "out", "--quiet"), str(split), "this split is for other data"
    )
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())  # as with too many folds
