"""Peak resident memory and CPU seconds of one horse_5fold run, this checkout against an earlier commit, side by side.

    python benchmarks/fold_memory.py                       # fold 0, run 0, --jobs 1, 3 repeats
    python benchmarks/fold_memory.py --reference 30f8e9e --repeats 5 --jobs 2
    python benchmarks/fold_memory.py --where --repeats 1   # also where each tree's peak goes
    python benchmarks/fold_memory.py --runs 3 --repeats 1  # three runs of fold 0, which share the caches

The reference commit is extracted with ``git archive`` into a scratch folder. Each run is
``brainprog evolve`` of fold 0, run 0 of ``experiments/horse_5fold.toml`` (population 30, 30
generations, 196 training and 49 test horses at 160x120; ``--runs N``: runs 0 to N-1) in a fresh
folder, started from the scratch folder with that tree on PYTHONPATH; the two trees alternate.

Per run, from ``os.wait4`` on the command: the largest resident set of the command and of the
processes it waited for (its workers, each on its own), and its user + system CPU seconds; and the
largest sum of the RSS of the command and its workers, sampled every 0.2 s. Both trees must write the
same results table (train and test F, bit for bit) and the same best program. ``--where`` first runs
the same fold once per tree inside one process (``--jobs 1``) with a thread sampling, every 0.25 s,
its RSS and the bytes its terminal and map caches hold; it prints them at the largest sample.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pandas as pd
import psutil
from _common import extract, machine, run_from_tree
from protocol_speed import protocol_config

from brainprog.paths import checkout_root

DEFAULT_REFERENCE = "30f8e9e"
"""main before this round: the terminal cache kept every derivative."""


WHERE = r"""
import json, sys, threading, time
import psutil
from brainprog.cli import main
from brainprog.evolution import caches

process, samples, done = psutil.Process(), [], threading.Event()

def sample():
    while not done.wait(0.25):
        pairs = list(caches._CACHES.values())
        held = [sum(pair[i].used_bytes for pair in pairs) for i in (0, 1)]
        samples.append((process.memory_info().rss, *held))

threading.Thread(target=sample, daemon=True).start()
main(["evolve", sys.argv[1], "--out", sys.argv[2], "--jobs", "1", "--quiet"])
done.set()
rss, terminals, maps = (value / 2**20 for value in max(samples))
print(json.dumps({"rss": rss, "terminals": terminals, "maps": maps}))
"""


def where(source: Path, config: Path, out: Path) -> dict:
    """At the largest RSS sample of one in-process run from ``source``: the RSS and the two caches' MiB."""
    return run_from_tree(source, WHERE, [str(config), str(out)], cwd=out.parent)


def run_fold(source: Path, config: Path, out: Path, jobs: int) -> dict:
    """Run ``brainprog evolve`` from ``source`` into ``out``: the largest RSS of one of its processes and of all
    of them together (MiB), CPU seconds, the results table and the best program."""
    env = dict(os.environ, PYTHONPATH=str(source))
    command = [sys.executable, "-m", "brainprog", "evolve", str(config), "--out", str(out), "--jobs", str(jobs)]
    process = subprocess.Popen(
        [*command, "--quiet"], env=env, cwd=out.parent, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    total, done = [0], threading.Event()

    def sample() -> None:
        parent = psutil.Process(process.pid)
        while not done.wait(0.2):
            try:
                tree = [parent, *parent.children(recursive=True)]
                total[0] = max(total[0], sum(one.memory_info().rss for one in tree))
            except psutil.Error:
                pass

    sampler = threading.Thread(target=sample)
    sampler.start()
    _, status, usage = os.wait4(process.pid, 0)
    done.set()
    sampler.join()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{source}: the run failed:\n{process.stderr.read().decode()[-2000:]}")
    process.stderr.close()
    return {
        "rss_mib": usage.ru_maxrss / 1024,
        "tree_mib": total[0] / 2**20,
        "cpu": usage.ru_utime + usage.ru_stime,
        "table": pd.read_csv(out / "results.csv")[["fold", "run", "train_f", "test_f"]],
        "best": (out / "best.json").read_text(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit to compare with")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--runs", type=int, default=1, help="runs of fold 0 (one process: they share its caches)")
    parser.add_argument("--where", action="store_true", help="also sample RSS and cache bytes in one process")
    args = parser.parse_args()
    print(f"machine: {machine()}; load average at start {os.getloadavg()[0]:.1f}")
    experiment = checkout_root() / "experiments" / "horse_5fold.toml"
    with tempfile.TemporaryDirectory(prefix="brainprog-fold-memory-") as scratch:
        scratch = Path(scratch)
        sources = {args.reference: extract(args.reference, scratch), "current": checkout_root()}
        config = protocol_config(experiment, full=False, out=scratch, name="fold.toml")
        config.write_text(config.read_text().replace("runs_per_fold = 1", f"runs_per_fold = {args.runs}"))
        if args.where:
            print("\n| code | peak RSS MiB (sampled) | terminal cache MiB | map cache MiB | rest MiB |")
            print("|---|---|---|---|---|")
            for name, source in sources.items():
                found = where(source, config, scratch / f"where-{name}")
                rest = found["rss"] - found["terminals"] - found["maps"]
                print(f"| {name} | {found['rss']:.0f} | {found['terminals']:.0f} | {found['maps']:.0f} | {rest:.0f} |")
        print(f"\nfold 0, {args.runs} run(s) of {experiment.name}, --jobs {args.jobs}")
        print("\n| repeat | code | peak RSS MiB (largest process) | all processes, sampled | CPU s |")
        print("|---|---|---|---|---|")
        results: dict[str, list[dict]] = {name: [] for name in sources}
        for repeat in range(args.repeats):
            for name, source in sources.items():
                result = run_fold(source, config, scratch / f"{name}-{repeat}", args.jobs)
                results[name].append(result)
                print(
                    f"| {repeat} | {name} | {result['rss_mib']:.0f} | {result['tree_mib']:.0f} | {result['cpu']:.1f} |",
                    flush=True,
                )
    runs = [result for found in results.values() for result in found]
    same = all(r["table"].equals(runs[0]["table"]) and r["best"] == runs[0]["best"] for r in runs)
    print(f"\nthe same train and test F and best program in every run: {'yes' if same else 'NO'}")
    for name, found in results.items():
        rss = sorted(max(r["rss_mib"], r["tree_mib"]) for r in found)
        cpu = sorted(r["cpu"] for r in found)
        print(f"{name}: peak RSS {rss[0]:.0f}-{rss[-1]:.0f} MiB, CPU {cpu[0]:.1f}-{cpu[-1]:.1f} s (best {cpu[0]:.1f})")
    best = {name: min(r["cpu"] for r in found) for name, found in results.items()}
    print(f"CPU seconds, current / reference (best of each): {best['current'] / best[args.reference]:.3f}")
    print(f"load average at end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
