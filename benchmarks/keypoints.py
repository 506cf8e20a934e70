"""Attention-based keypoint selection (papers/002 Eq. 5 and 7) against uniform selection, on DAVIS.

The papers/002 front end keeps the image features of highest p_i ∝ S·w_i·[1 − IOR]. On each
frame of a DAVIS sequence with masks, OpenCV's ORB finds up to ``--orb`` keypoints; for a
target retention r of the keypoints that lie inside the object mask, this script counts how
many keypoints in all each selection must keep to retain r of the object's ones:

* attention: keypoints taken in order of :func:`brainprog.tracking.fixations.keypoint_priority`
  (ties in random order), with S the saliency of a source below and W = 1 − IOR from the
  fixations made on earlier frames (one fixation a frame, the mode of P_fix, Eq. 1; IOR decays
  by 0.8 a frame), and also without IOR (S alone);
* uniform: keypoints taken in random order (the mean over 20 orders).

Saliency sources: ``itti`` (bottom-up Itti-Koch at 214x120) and ``taught`` (the default taught
tracker's ensemble map, taught on frames 0-9 as ``brainprog teach`` does, its combined map
without gating). Frames 10 on are measured for both. Reported: the share of all keypoints kept
and the ratio attention / uniform (below 1: attention keeps fewer keypoints for the same
retention of object keypoints), per sequence and summed over the sequences.

    python benchmarks/keypoints.py --out results/keypoints   # all 15 shared sequences
    python benchmarks/keypoints.py --sequences blackswan --out results/keypoints/blackswan
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

from brainprog.datasets.videos import open_video  # noqa: E402
from brainprog.protocol.teaching import read_teaching_frames, teach  # noqa: E402
from brainprog.tracking.attention import Attention  # noqa: E402
from brainprog.tracking.detectors import resolve_detector  # noqa: E402
from brainprog.tracking.fixations import IORMap, IORParams, keypoint_priority, next_fixation  # noqa: E402

RETENTIONS = (0.5, 0.8, 0.9)
TEACH = 10


def needed(order: np.ndarray, inside: np.ndarray, retention: float) -> int:
    """Keypoints kept, taking them in ``order``, until ``retention`` of the inside ones are kept."""
    target = int(np.ceil(retention * inside.sum()))
    return int(np.searchsorted(np.cumsum(inside[order]), target) + 1)


def saliency_sources(video, teach_budget: float, seed: int):
    """name -> function(rgb) giving a saliency map (any size) for the frame."""
    itti = resolve_detector("itti", resolution=(214, 120))
    model = teach(read_teaching_frames(video, tuple(range(TEACH))), budget_seconds=teach_budget, seed=seed)
    attention = Attention(model)

    def taught(rgb):
        small = cv2.resize(rgb, model.resolution, interpolation=cv2.INTER_AREA)
        return attention.combine(attention.maps(small))

    return {"itti": lambda rgb: itti.detect(rgb).saliency, "taught": taught}


def measure(frames, source, *, orb: int, rng: np.random.Generator, ior_params: IORParams) -> dict:
    detector = cv2.ORB_create(nfeatures=orb)
    counts = {f"{kind}_{r}": 0 for kind in ("attention", "attention_no_ior", "uniform") for r in RETENTIONS}
    totals = {"keypoints": 0, "inside": 0, "frames": 0}
    ior = None
    for frame in frames[TEACH:]:
        if frame.truth.mask is None or not frame.truth.mask.any():
            continue
        saliency = source(frame.rgb)
        shape = frame.rgb.shape[:2]
        if ior is None:
            ior = IORMap(saliency.shape, frame_shape=shape, decay=ior_params.decay)
        keypoints = detector.detect(cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY), None)
        points = np.array([k.pt for k in keypoints], float).reshape(-1, 2)
        cols = np.clip(np.round(points[:, 0]).astype(int), 0, shape[1] - 1)
        rows = np.clip(np.round(points[:, 1]).astype(int), 0, shape[0] - 1)
        inside = frame.truth.mask[rows, cols]
        if not inside.any():
            continue
        with_ior = keypoint_priority(points, saliency, ior=ior, frame_shape=shape)
        plain = keypoint_priority(points, saliency, frame_shape=shape)
        shuffle = rng.permutation(len(points))
        orders = {
            "attention": shuffle[np.argsort(-with_ior[shuffle], kind="stable")],
            "attention_no_ior": shuffle[np.argsort(-plain[shuffle], kind="stable")],
        }
        for r in RETENTIONS:
            for kind, order in orders.items():
                counts[f"{kind}_{r}"] += needed(order, inside, r)
            counts[f"uniform_{r}"] += np.mean([needed(rng.permutation(len(points)), inside, r) for _ in range(20)])
        totals["keypoints"] += len(points)
        totals["inside"] += int(inside.sum())
        totals["frames"] += 1
        ior.decay()
        fixation = next_fixation(saliency, ior=ior, frame_shape=shape)
        if fixation is not None:
            ior.reinforce(fixation.position, ior_params.sigma * saliency.shape[1])
    return {**totals, **{key: float(value) for key, value in counts.items()}}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--videos", type=Path, default=Path("/work/shared/data/videos"))
    parser.add_argument("--sequences", nargs="+", help="sequence names without davis2016- (default: all)")
    parser.add_argument("--orb", type=int, default=1000, help="ORB keypoints per frame (nfeatures)")
    parser.add_argument("--budget", type=float, default=10.0, help="seconds of teaching evolution per sequence")
    parser.add_argument("--seed", type=int, default=2027)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    args.sequences = args.sequences or sorted(
        p.name.removeprefix("davis2016-") for p in args.videos.iterdir() if p.name.startswith("davis2016-")
    )
    results = []
    for name in args.sequences:
        video = open_video(args.videos / f"davis2016-{name}")
        frames = list(video)
        began = time.perf_counter()
        for source_name, source in saliency_sources(video, args.budget, args.seed).items():
            row = measure(frames, source, orb=args.orb, rng=np.random.default_rng(args.seed), ior_params=IORParams())
            results.append({"sequence": video.name, "saliency": source_name, **row})
        print(f"{video.name}: {time.perf_counter() - began:.0f} s", flush=True)
    (args.out / "keypoints.json").write_text(json.dumps(results, indent=1) + "\n")
    lines = [
        f"Machine: {machine()}; ORB nfeatures {args.orb}, frames {TEACH}+ of each sequence, seed {args.seed}",
        "",
        "Share of all keypoints kept to retain r of the object's keypoints (ratio to uniform in brackets)",
        "",
        "| sequence | saliency | keypoints/frame | inside share | r | uniform | S·(1−IOR) | S alone |",
        "|---|---|---|---|---|---|---|---|",
    ]
    sums = {}
    for row in results:
        total = sums.setdefault(
            row["saliency"], {"sequence": f"all {len(args.sequences)}", "saliency": row["saliency"]}
        )
        for key, value in row.items():
            if key not in ("sequence", "saliency"):
                total[key] = total.get(key, 0) + value
    for row in results + list(sums.values()) * (len(args.sequences) > 1):
        for r in RETENTIONS:
            uniform = row[f"uniform_{r}"] / row["keypoints"]
            cells = [
                f"{row[f'{kind}_{r}'] / row['keypoints']:.3f} ({row[f'{kind}_{r}'] / row[f'uniform_{r}']:.2f})"
                for kind in ("attention", "attention_no_ior")
            ]
            lines.append(
                f"| {row['sequence']} | {row['saliency']} | {row['keypoints'] / row['frames']:.0f} | "
                f"{row['inside'] / row['keypoints']:.3f} | {r} | {uniform:.3f} | {cells[0]} | {cells[1]} |"
            )
    (args.out / "keypoints.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
