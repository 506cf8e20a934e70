"""Committees of one fold's evolved programs, chosen on the training images, scored on that fold's test images.

For each fold of a checked-in protocol result (default ``results/horse_5fold_prior``), the fold's runs
share its training images and none saw its test images. A committee of k of them
(:class:`brainprog.programs.committee.Committee`) is chosen on the training images only, two ways:

* **by training F**: the k runs with the highest recorded training F, combined by the ``mean`` of
  the max-normalised |SM| and by the ``rank`` rule;
* **greedy**: Caruana-style forward ensemble selection with replacement on the training images:
  start empty, k times add the run (again, if it helps most) that maximises the committee's training
  F; a run chosen n times has weight n (the ``mean`` rule, weighted).

Each committee is then scored on the fold's test images at the protocol's resolution, as
``brainprog score`` scores it (a degenerate map scores 0). Prints a table per selection and rule
(test F per fold and k, the mean over folds), the test and training F at the k chosen by the training
F ("auto"), and the CPU ms per image of ``Committee.detect`` at the protocol's resolution for each k
(the top-k committees of every fold, and each fold's greedy committee at its auto k, each timed on
that fold's test images, all in this run).

    python benchmarks/committee.py [--results DIR] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpu_ms_per_item, machine  # noqa: E402

from brainprog.ads import skeleton  # noqa: E402
from brainprog.ads.saliency import ImageTerminals, StreamParams, detection_from_saliency  # noqa: E402
from brainprog.datasets.folds import read_folds_csv, train_test  # noqa: E402
from brainprog.paths import checkout_root  # noqa: E402
from brainprog.programs.committee import Committee  # noqa: E402
from brainprog.programs.files import load_single_program  # noqa: E402
from brainprog.programs.run import saliency  # noqa: E402
from brainprog.protocol.config import config_from_dict  # noqa: E402
from brainprog.protocol.experiment import open_dataset  # noqa: E402
from brainprog.protocol.results import ResultsFolder  # noqa: E402
from brainprog.protocol.scoring import detection_scores  # noqa: E402
from brainprog.records import read_json  # noqa: E402

TIMING_REPEATS = 3


def _member_maps(loaded, images, rule: str) -> np.ndarray:
    """Each image's :func:`skeleton.member_map` of one program (its saliency map at its own size)."""
    maps = []
    for rgb, _ in images:
        sm = saliency(loaded.program, ImageTerminals(rgb), loaded.params)[0]
        maps.append(skeleton.member_map(sm, sm.shape, rule))
    return np.stack(maps)


def _scores(combined: np.ndarray, images, threshold: float) -> float:
    """Mean F of combined maps (one per image), each proto-object at its image's size, as ``brainprog score``."""
    params = StreamParams(proto_threshold=threshold)
    return float(
        np.mean(
            [
                detection_scores(detection_from_saliency(m, rgb.shape[:2], params, {}), truth)[0]
                for m, (rgb, truth) in zip(combined, images)
            ]
        )
    )


def _combined(maps: np.ndarray, counts) -> np.ndarray:
    """The weighted mean over members (axis 0) of their maps, as :func:`skeleton.combine_saliency` forms it."""
    total = np.zeros(maps.shape[1:], np.float32)
    for member, count in enumerate(counts):
        if count:
            total += np.float32(count) * maps[member]
    return total / np.float32(sum(counts))


def _greedy(maps: np.ndarray, images, threshold: float, steps: int) -> list[list[int]]:
    """Forward selection with replacement: the member counts after each of ``steps`` additions."""
    counts, chosen = [0] * len(maps), []
    for _ in range(steps):
        trials = []
        for member in range(len(maps)):
            trial = counts.copy()
            trial[member] += 1
            trials.append((_scores(_combined(maps, trial), images, threshold), -member, trial))
        counts = max(trials)[2]
        chosen.append(counts)
    return chosen


def fold_tables(folder: ResultsFolder) -> dict:
    """Per fold: the test and training F of every selection, rule and k, and the top-k committees' ms per image."""
    config = config_from_dict(read_json(folder.experiment_json, what="experiment record")["config"])
    mapping, _ = read_folds_csv(folder.folds_csv)
    dataset = open_dataset(config)
    resolution = tuple(config.data.resolution)
    runs = folder.runs()
    out = {}
    for fold in sorted({r.group for r in runs}):
        ranked = sorted((r for r in runs if r.group == fold), key=lambda r: -r.train_f)
        loaded = [load_single_program(r.program, use="as a committee member") for r in ranked]
        threshold = loaded[0].params.proto_threshold
        train_stems, test_stems = train_test(mapping, fold)
        parts = {
            name: [dataset.subset(stems).load(i, resolution=resolution) for i in range(len(stems))]
            for name, stems in (("train", train_stems), ("test", test_stems))
        }
        n = len(loaded)
        row = {"runs": [r.run for r in ranked], "train_f": [r.train_f for r in ranked]}
        for rule in skeleton.COMBINATION_RULES:
            maps = {part: np.stack([_member_maps(m, images, rule) for m in loaded]) for part, images in parts.items()}
            top = [[1] * k + [0] * (n - k) for k in range(1, n + 1)]
            choices = {"top": top}
            if rule == "mean":
                choices["greedy"] = _greedy(maps["train"], parts["train"], threshold, n)
            for selection, counts_per_k in choices.items():
                row[f"{selection}_{rule}"] = {
                    part: [_scores(_combined(maps[part], counts), parts[part], threshold) for counts in counts_per_k]
                    for part in ("train", "test")
                } | {"counts": counts_per_k}
        row["ms"] = [
            cpu_ms_per_item(
                Committee(loaded[:k], proto_threshold=threshold).detect, parts["test"], repeat=TIMING_REPEATS
            )
            for k in range(1, n + 1)
        ]
        greedy = row["greedy_mean"]
        counts = greedy["counts"][int(np.argmax(greedy["train"]))]
        chosen = [(m, c) for m, c in zip(loaded, counts) if c]
        weights = tuple(float(c) for _, c in chosen)
        picked = Committee([m for m, _ in chosen], weights=weights, proto_threshold=threshold)
        row["greedy_auto_ms"] = cpu_ms_per_item(picked.detect, parts["test"], repeat=TIMING_REPEATS)
        out[fold] = row
        print(f"fold {fold} done", file=sys.stderr, flush=True)
    return out


def _print_table(title: str, rows: dict, key: str) -> None:
    ks = len(next(iter(rows.values()))[key]["test"])
    print(f"\n{title}\n\n| fold | " + " | ".join(f"k={k}" for k in range(1, ks + 1)) + " | auto (k) |")
    print("|---" * (ks + 2) + "|")
    autos = []
    for fold, row in rows.items():
        train, test = row[key]["train"], row[key]["test"]
        k = int(np.argmax(train))  # the first k of the highest training F
        autos.append(test[k])
        print(f"| {fold} | " + " | ".join(f"{v:.3f}" for v in test) + f" | {test[k]:.3f} ({k + 1}) |")
    means = np.mean([row[key]["test"] for row in rows.values()], axis=0)
    print("| **mean** | " + " | ".join(f"**{v:.3f}**" for v in means) + f" | **{np.mean(autos):.3f}** |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=checkout_root() / "results" / "horse_5fold_prior")
    parser.add_argument("--json", type=Path, default=None, help="also write every number as JSON")
    args = parser.parse_args(argv)
    print(f"Machine: {machine()}; {args.results}")
    rows = fold_tables(ResultsFolder(args.results))
    for key, title in (
        ("top_mean", "Top k by training F, mean of max-normalised |SM| (test F):"),
        ("top_rank", "Top k by training F, mean rank (test F):"),
        ("greedy_mean", "Greedy forward selection with replacement on the training images, k additions (test F):"),
    ):
        _print_table(title, rows, key)
    ms = np.mean([row["ms"] for row in rows.values()], axis=0)
    print("\nCPU ms per image of Committee.detect at the protocol's resolution, top k (mean over folds):\n")
    print("| k | " + " | ".join(str(k) for k in range(1, len(ms) + 1)) + " |\n" + "|---" * (len(ms) + 1) + "|")
    print("| ms | " + " | ".join(f"{v:.1f}" for v in ms) + " |")
    greedy_ms = [row["greedy_auto_ms"] for row in rows.values()]
    each = ", ".join(f"{v:.1f}" for v in greedy_ms)
    print(f"\nGreedy committee at auto k, CPU ms per image by fold: {each} (mean {np.mean(greedy_ms):.1f})")
    for fold, row in rows.items():
        print(f"fold {fold} greedy counts per k: {row['greedy_mean']['counts']}")
    if args.json:
        args.json.write_text(json.dumps({str(k): v for k, v in rows.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
