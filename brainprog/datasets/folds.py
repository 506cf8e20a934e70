"""Deterministic k-fold splits, optionally grouped, and their CSV files.

A split is a mapping ``{item: fold}`` with folds ``0 … k-1``. It is computed from the
sorted item keys and a seed only, so the same set and seed always give the same split.
Grouped splits keep every item of a group (e.g. all frames of one video) in one fold.
The CSV form has the columns ``item,group,fold``, one row per item, sorted by item.

A split can also be given: a *split file* (``data.folds_file``, the protocols' own in
``data/annotations/folds/``) names the fold of every group, ``group,fold`` one row per group
(an image of a set is its own group, a sequence's frames share the sequence's); the items
take their group's fold.
"""

from __future__ import annotations

import csv
import io
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from brainprog.datasets.images import ImageSet
from brainprog.errors import ConfigError, DataError
from brainprog.safety import read_text, write_atomic

__all__ = [
    "CSV_COLUMNS",
    "SPLIT_COLUMNS",
    "assign_folds",
    "train_test",
    "write_folds_csv",
    "read_folds_csv",
    "write_split_file",
    "read_split_file",
    "split_folds",
    "folds_for",
]

CSV_COLUMNS = ("item", "group", "fold")
SPLIT_COLUMNS = ("group", "fold")
"""The columns of a split file: the fold of each group."""


def assign_folds(
    keys: Iterable[str],
    *,
    k: int = 5,
    seed: int = 0,
    groups: Mapping[str, str] | None = None,
) -> dict[str, int]:
    """Assign each key to one of ``k`` folds.

    The sorted groups (each key is its own group when ``groups`` is None) are shuffled
    with ``numpy.random.default_rng(seed)``, then stably sorted by size, largest first,
    and each is given to the fold with the fewest items so far (lowest fold on ties).
    Without groups this is a seeded round-robin: fold sizes differ by at most one.

    Parameters
    ----------
    keys : iterable of str
        Unique item keys; their order does not matter.
    k : int
        Number of folds, at least 2 and at most the number of groups.
    seed : int
        Seed of the shuffle.
    groups : mapping of str to str, optional
        Group of each key; all keys of one group land in the same fold.

    Returns
    -------
    dict
        ``{key: fold}``, folds in ``0 … k-1``, keys in sorted order.

    Raises
    ------
    ConfigError
        ``k`` is not an integer of at least 2.
    DataError
        Duplicate keys, a key without group, or fewer groups than ``k``.
    """
    keys = list(keys)
    if len(set(keys)) != len(keys):
        raise DataError("cannot assign folds: item keys are not unique")
    if not isinstance(k, (int, np.integer)) or k < 2:
        raise ConfigError(f"number of folds k must be an integer of at least 2, got {k!r}")
    if groups is None:
        groups = {key: key for key in keys}
    missing = [key for key in keys if key not in groups]
    if missing:
        raise DataError(f"cannot assign folds: item {missing[0]!r} has no group")
    members: dict[str, list[str]] = {}
    for key in sorted(keys):
        members.setdefault(groups[key], []).append(key)
    names = sorted(members)
    if k > len(names):
        unit = "items" if all(len(m) == 1 for m in members.values()) else "groups"
        raise DataError(f"cannot make {k} folds from {len(names)} {unit}")
    rng = np.random.default_rng(seed)
    shuffled = [names[i] for i in rng.permutation(len(names))]
    shuffled.sort(key=lambda name: -len(members[name]))
    sizes = [0] * k
    mapping: dict[str, int] = {}
    for name in shuffled:
        fold = sizes.index(min(sizes))
        sizes[fold] += len(members[name])
        for key in members[name]:
            mapping[key] = fold
    return {key: mapping[key] for key in sorted(mapping)}


def train_test(mapping: Mapping[str, int], test_fold: int) -> tuple[list[str], list[str]]:
    """Split keys into training (every other fold) and testing (``test_fold``).

    Returns
    -------
    train_keys, test_keys : list of str
        Both sorted.

    Raises
    ------
    ConfigError
        ``test_fold`` is not one of the mapping's folds.
    """
    folds = sorted(set(mapping.values()))
    if test_fold not in folds:
        raise ConfigError(f"test fold {test_fold!r} does not exist; the folds are {folds}")
    train = sorted(key for key, fold in mapping.items() if fold != test_fold)
    test = sorted(key for key, fold in mapping.items() if fold == test_fold)
    return train, test


def write_folds_csv(path: str | Path, mapping: Mapping[str, int], groups: Mapping[str, str] | None = None) -> Path:
    """Write a split as CSV (``item,group,fold``, sorted by item), atomically; returns the path.

    ``groups`` defaults to each item being its own group. Parent folders are created.
    """
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for item in sorted(mapping):
        group = item if groups is None else groups[item]
        writer.writerow((item, group, int(mapping[item])))
    return write_atomic(path, text.getvalue())


def read_folds_csv(path: str | Path) -> tuple[dict[str, int], dict[str, str]]:
    """Read a split written by :func:`write_folds_csv`.

    Returns
    -------
    mapping : dict
        ``{item: fold}``.
    groups : dict
        ``{item: group}``.

    Raises
    ------
    DataError
        Missing or unreadable file, wrong header, a row without three fields, an empty
        item or group, a fold that is not a non-negative integer, a repeated item, a
        group spread over several folds, or no rows.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: folds file not found")
    mapping: dict[str, int] = {}
    groups: dict[str, str] = {}
    fold_of_group: dict[str, int] = {}
    for where, (item, group, fold_text) in _rows(path, CSV_COLUMNS, what="folds file"):
        fold = _fold(where, fold_text)
        if item in mapping:
            raise DataError(f"{where}: item {item!r} appears twice")
        if fold_of_group.setdefault(group, fold) != fold:
            raise DataError(f"{where}: group {group!r} is in folds {fold_of_group[group]} and {fold}")
        mapping[item] = fold
        groups[item] = group
    if not mapping:
        raise DataError(f"{path}: folds file has no rows")
    return mapping, groups


def _rows(path: Path, columns: tuple[str, ...], *, what: str):
    """``(where, fields)`` of every non-empty row of the CSV file ``path`` whose header is ``columns``
    (fields stripped, none empty; ``where``: ``path: line N``); DataError on any problem."""
    text = read_text(path, what=what, error=DataError)
    rows = csv.reader(io.StringIO(text, newline=""), strict=True)
    names = ",".join(columns)
    try:
        header = next(rows, None)
        if header is None or tuple(h.strip() for h in header) != columns:
            found = "nothing" if header is None else ",".join(header)
            raise DataError(f"{path}: expected the header {names}, found {found}")
        for row in rows:
            where = f"{path}: line {rows.line_num}"
            if not row:
                continue
            if len(row) != len(columns):
                raise DataError(f"{where} has {len(row)} fields, expected {len(columns)} ({names})")
            fields = [field.strip() for field in row]
            if not all(fields[:-1]):
                raise DataError(f"{where} has an empty {' or '.join(columns[:-1])}")
            yield where, fields
    except csv.Error as exc:
        raise DataError(f"{path}: line {rows.line_num}: malformed CSV ({exc})") from exc


def _fold(where: str, text: str) -> int:
    if not (text.isascii() and text.isdigit()):
        raise DataError(f"{where}: fold {text!r} is not a non-negative integer")
    return int(text)


def write_split_file(path: str | Path, mapping: Mapping[str, int], groups: Mapping[str, str]) -> Path:
    """Write the split of ``mapping`` (items to folds) as a split file, one row per group sorted by group.

    Raises
    ------
    DataError
        Two items of one group in different folds.
    """
    folds: dict[str, int] = {}
    for item, fold in mapping.items():
        if folds.setdefault(groups[item], int(fold)) != fold:
            raise DataError(f"{path}: group {groups[item]!r} is in folds {folds[groups[item]]} and {fold}")
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(SPLIT_COLUMNS)
    writer.writerows(sorted(folds.items()))
    return write_atomic(path, text.getvalue())


def read_split_file(path: str | Path) -> dict[str, int]:
    """The fold of every group a split file names (see the module docstring).

    Raises
    ------
    DataError
        Missing or unreadable file, wrong header, a row without two fields, an empty group, a fold
        that is not a non-negative integer, a repeated group, or no rows.
    """
    folds: dict[str, int] = {}
    for where, (group, fold_text) in _rows(Path(path), SPLIT_COLUMNS, what="split file"):
        if group in folds:
            raise DataError(f"{where}: group {group!r} appears twice")
        folds[group] = _fold(where, fold_text)
    if not folds:
        raise DataError(f"{path}: split file has no rows")
    return folds


def split_folds(image_set: ImageSet, path: str | Path, *, k: int) -> dict[str, int]:
    """The split a split file gives ``image_set``: each item takes its group's fold.

    Raises
    ------
    DataError
        The file names a group the set does not have or lacks one it has, or its folds are not
        ``0 … k-1``: one line naming the file and the first difference.
    """
    folds = read_split_file(path)
    groups = image_set.groups
    missing = sorted(set(groups.values()) - set(folds))
    if missing:
        raise DataError(
            f"{path}: no fold for {len(missing)} of the groups of {image_set.root} (e.g. {missing[0]!r}); "
            "this split is for other data"
        )
    extra = sorted(set(folds) - set(groups.values()))
    if extra:
        raise DataError(
            f"{path}: {len(extra)} groups that {image_set.root} does not have (e.g. {extra[0]!r}); "
            "this split is for other data"
        )
    if set(folds.values()) != set(range(k)):
        raise DataError(f"{path}: folds {sorted(set(folds.values()))}, but data.folds = {k} (folds 0 to {k - 1})")
    return {item: folds[groups[item]] for item in sorted(groups)}


def folds_for(
    image_set: ImageSet, *, k: int = 5, seed: int = 0, path: str | Path, split: str | Path | None = None
) -> dict[str, int]:
    """The ``k``-fold split of ``image_set``, kept in the CSV file ``path`` (an experiment's folds.csv).

    With a ``split`` file the split is that file's (:func:`split_folds`), and an existing ``path``
    must hold the same. Otherwise an existing file is used when it lists exactly the set's items
    with the same groups and ``k`` folds, so a split edited by hand is kept, also on resume; else
    the split is computed with :func:`assign_folds` (grouped by :attr:`ImageItem.group`) and the
    file is (re)written, with a warning if it existed.

    Raises
    ------
    DataError
        The existing file is malformed (it is left untouched), the set is too small, the split
        file does not match the set, or the existing file holds another split than it.
    """
    path = Path(path)
    groups = image_set.groups
    if split is not None:
        mapping = split_folds(image_set, split, k=k)
        if path.exists() and read_folds_csv(path)[0] != mapping:
            raise DataError(f"{path}: holds another split than {split}; resuming would mix two splits")
        if not path.exists():
            write_folds_csv(path, mapping, groups)
        return mapping
    if path.exists():
        mapping, cached_groups = read_folds_csv(path)
        if cached_groups == groups and set(mapping.values()) == set(range(k)):
            return mapping
        warnings.warn(f"{path}: does not match the image set {image_set.root}; rewriting it", stacklevel=2)
    try:
        mapping = assign_folds(image_set.stems, k=k, seed=seed, groups=groups)
    except DataError as exc:
        raise DataError(f"{image_set.root}: data.folds = {k}: {exc}") from None
    write_folds_csv(path, mapping, groups)
    return mapping
