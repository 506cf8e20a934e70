"""Wall time of an evolution protocol with this checkout against an earlier commit, side by side.

    python benchmarks/protocol_speed.py                       # fold 0, run 0 of horse_5fold, 2 repeats
    python benchmarks/protocol_speed.py --full --repeats 1    # the whole horse_5fold protocol
    python benchmarks/protocol_speed.py --reference 980474b --config experiments/horse_5fold.toml
    python benchmarks/protocol_speed.py --same-baselines     # this checkout without the pixel classifier

The reference commit is extracted with ``git archive`` into a temporary folder and run from
there with this checkout's Python environment (its dependencies are the same); the two are
run one after the other, alternating, so that both see the same load. Each run is
``brainprog evolve CONFIG --jobs J --quiet`` in a fresh folder. The script checks that both
give the same results table (train and test F of every run, bit for bit) and prints the
ratios: whole command, and evolution alone (the runs' ``evolution_seconds``). ``--same-baselines``
sets ``protocol.pixel_classifier = false`` for this checkout, so that both compute the same
baselines (Itti-Koch and the ellipse) when the reference predates the pixel classifier. The last line
is ``protocol_speedup=<reference wall / current wall>``. On a shared machine the CPU seconds of each
command (its worker processes included) are the steadier measure; their ratio is printed too.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import pandas as pd
from _common import extract, machine

from brainprog.paths import checkout_root, shared_data_dir

DEFAULT_REFERENCE = "980474b"
"""The engine before the second round of speed work."""


def protocol_config(config: Path, *, full: bool, out: Path, name: str, extra: str = "") -> Path:
    """The config with ``{shared}`` resolved, its split file named by its absolute path (the copy lives
    elsewhere), ``extra`` lines added to ``[protocol]`` and, unless ``full``, only fold 0 and one run; written
    to ``out/name``."""
    text = config.read_text().replace("{shared}", str(shared_data_dir()))
    folds_file = tomllib.loads(text).get("data", {}).get("folds_file")
    if folds_file and not Path(folds_file).is_absolute():
        text = text.replace(f'"{folds_file}"', f'"{(config.parent / folds_file).resolve()}"')
    if "[protocol]" not in text:
        text += "\n[protocol]\n"
    lines = [extra] if extra else []
    if not full:
        runs = tomllib.loads(text)["protocol"].get("runs_per_fold")
        text = text.replace(f"runs_per_fold = {runs}", "runs_per_fold = 1") if runs else text
        lines += ["test_folds = [0]"] + ([] if runs else ["runs_per_fold = 1"])
    text = text.replace("[protocol]", "\n".join(["[protocol]", *lines]), 1)
    path = out / name
    path.write_text(text)
    return path


def run_protocol(source: Path, config: Path, out: Path, jobs: int) -> dict:
    """Run ``brainprog evolve`` from ``source`` into ``out``: wall and CPU seconds (with its worker processes),
    the runs' evolution seconds and the results table."""
    env = dict(os.environ, PYTHONPATH=str(source))
    command = [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--jobs", str(jobs)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([*command, "--quiet"], check=True, env=env, cwd=out.parent, capture_output=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    table = pd.read_csv(out / "results.csv")
    return {"wall": wall, "cpu": cpu, "evolution": float(table["evolution_seconds"].sum()), "table": table}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit to compare with")
    parser.add_argument("--current", help="a commit to measure instead of this working tree")
    parser.add_argument("--config", type=Path, default=checkout_root() / "experiments" / "horse_5fold.toml")
    parser.add_argument("--full", action="store_true", help="every fold and run (default: fold 0, run 0)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--same-baselines", action="store_true", help="leave out this checkout's pixel classifier")
    args = parser.parse_args()

    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="brainprog-protocol-speed-") as scratch:
        scratch = Path(scratch)
        current = checkout_root() if args.current is None else extract(args.current, scratch)
        sources = {args.reference: extract(args.reference, scratch), "current": current}
        configs = {
            args.reference: protocol_config(args.config, full=args.full, out=scratch, name="reference.toml"),
            "current": protocol_config(
                args.config,
                full=args.full,
                out=scratch,
                name="current.toml",
                extra="pixel_classifier = false" if args.same_baselines else "",
            ),
        }
        scope = "all folds and runs" if args.full else "fold 0, run 0"
        same = ", this checkout without the pixel classifier" if args.same_baselines else ""
        print(f"config: {args.config.name} ({scope}), jobs {args.jobs}{same}")
        print("\n| repeat | code | wall s | CPU s | evolution s |\n|---|---|---|---|---|")
        results: dict[str, list[dict]] = {name: [] for name in sources}
        for repeat in range(args.repeats):
            for name, source in sources.items():
                result = run_protocol(source, configs[name], scratch / f"{name}-{repeat}", args.jobs)
                results[name].append(result)
                print(
                    f"| {repeat} | {name} | {result['wall']:.1f} | {result['cpu']:.1f} | {result['evolution']:.1f} |",
                    flush=True,
                )
        columns = ["fold", "run", "train_f", "test_f"]
        reference, current = results[args.reference][0]["table"], results["current"][0]["table"]
        identical = reference[columns].equals(current[columns])
        print(f"\nsame train and test F in every run: {'yes' if identical else 'NO'}")
        best = {name: min(r["wall"] for r in runs) for name, runs in results.items()}
        evolution = {name: min(r["evolution"] for r in runs) for name, runs in results.items()}
        cpu = {name: min(r["cpu"] for r in runs) for name, runs in results.items()}
        print(f"evolution alone: {evolution[args.reference] / evolution['current']:.2f}x")
        print(f"CPU seconds: {cpu[args.reference] / cpu['current']:.2f}x")
        print(f"load average at end {os.getloadavg()[0]:.1f}")
        print(f"protocol_speedup={best[args.reference] / best['current']:.2f}")


if __name__ == "__main__":
    main()
