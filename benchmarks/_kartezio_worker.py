"""Runs inside Kartezio's own virtual environment (made by benchmarks/kartezio.py); never imports brainprog.

Reads a fold from an ``.npz`` (``train_x``/``test_x``: N x H x W x 3 uint8 RGB, ``train_y``: N x
H x W uint8 masks 0/1), evolves a Kartezio Cartesian-GP pipeline through its Python API for a
wall-clock budget (its ``readers.py`` is not used), and writes the elite's test masks and its
counts to another ``.npz``. Kartezio is used as an installed external package only.

    python -P _kartezio_worker.py fold.npz out.npz --budget 60 --seed 1   # -P: this folder holds kartezio.py
    python -P _kartezio_worker.py fold.npz out.npz --evals-only 20   # uncached evaluations/s, no evolution
"""

from __future__ import annotations

import argparse
import sys
import time

import cv2
import numpy as np


def channels(images: np.ndarray) -> list[list[np.ndarray]]:
    """Kartezio's input form: per image, a list of 2-D uint8 matrices (RGB then HSV channels)."""
    out = []
    for rgb in images:
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        out.append(
            [np.ascontiguousarray(rgb[..., c]) for c in range(3)]
            + [np.ascontiguousarray(hsv[..., c]) for c in range(3)]
        )
    return out


def trainer(n_inputs: int, nodes: int, children: int):
    from kartezio.core.endpoints import EndpointThreshold
    from kartezio.core.fitness import IoU
    from kartezio.evolution.base import KartezioTrainer
    from kartezio.primitives.matrix import default_matrix_lib

    model = KartezioTrainer(n_inputs, nodes, default_matrix_lib(), EndpointThreshold(128), IoU())
    model.set_n_children(children)
    model.set_mutation_rates(node_rate=0.15, out_rate=0.2)  # the rates of Kartezio's published runs
    return model


def main(argv=None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("fold", help="input .npz")
    parser.add_argument("out", help="output .npz")
    parser.add_argument("--budget", type=float, default=60.0, help="seconds of evolution")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--nodes", type=int, default=30)
    parser.add_argument("--children", type=int, default=4)
    parser.add_argument("--evals-only", type=int, default=0, metavar="N", help="time N random pipelines instead")
    args = parser.parse_args(argv)
    np.random.seed(args.seed)  # noqa: NPY002 - Kartezio draws from the global NumPy generator
    data = np.load(args.fold)
    train_x = channels(data["train_x"])
    model = trainer(len(train_x[0]), args.nodes, args.children)
    if args.evals_only:
        model.model.initialize(1)
        decoder = model.decoder
        started = time.perf_counter()
        for _ in range(args.evals_only):
            genotype = model.strategy.initializer.random()
            decoder.decode(genotype, train_x)
        seconds = time.perf_counter() - started
        np.savez(args.out, image_evaluations=args.evals_only * len(train_x), seconds=seconds)
        return 0
    train_y = [[mask.astype(np.uint8)] for mask in data["train_y"]]
    from kartezio.helpers import Observer

    evolver = model.model.evolver

    class Budget(Observer):
        """Stops the loop once ``budget`` seconds have passed (checked after every generation)."""

        def __init__(self, budget):
            self.deadline = time.perf_counter() + budget

        def update(self, event) -> None:
            if time.perf_counter() >= self.deadline:
                evolver.n_iterations = evolver.current_iteration

    model.model.initialize(10**9)
    model.model.attach(Budget(args.budget))
    started = time.perf_counter()
    elite, _ = model.model.evolve(train_x, train_y)
    seconds = time.perf_counter() - started
    generations = evolver.current_iteration
    test_x = channels(data["test_x"])
    predicted, _ = model.decoder.decode(elite, test_x)
    masks = np.stack([(p[0] > 0).astype(np.uint8) for p in predicted])
    train_fitness = float(model.model.population.get_fitness()[0])  # the elite's 1 - mean IoU
    np.savez(
        args.out,
        test_masks=masks,
        seconds=seconds,
        generations=generations,
        image_evaluations=(generations + 1) * args.children * len(train_x),
        train_iou=1.0 - train_fitness,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
