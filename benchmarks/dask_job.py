"""A whole ``brainprog evolve`` job on the local pool (``--jobs 2``) and on two local Dask workers, side by side.

    python benchmarks/dask_job.py [--folds 2] [--runs 2] [--generations 30] [--repeats 2] [--reference e6a2e4c]

The job is horse_5fold reduced to its first ``--folds`` test folds x ``--runs`` runs (its seed, data,
GP settings and ``--generations``); ``--folds 5 --runs 6 --generations 30`` is the whole protocol.
Each repeat runs it, alternating, as

* ``brainprog evolve CONFIG --jobs 2`` (the local pool), and
* ``brainprog evolve CONFIG`` with ``[cluster] backend = "dask"`` and the ``scheduler_file`` of a
  ``dask scheduler`` and two ``dask worker --nthreads 1 --no-nanny`` processes on 127.0.0.1, started
  before the job (their start is not timed) and stopped after it, from this checkout and (the
  command, the scheduler and the workers with that tree on ``PYTHONPATH``) from ``--reference``, the
  latter also with the workers' profiler off (``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``),

each in a fresh results folder under the scratch folder, with ``OMP_NUM_THREADS=1``. Per job: wall
seconds, and CPU seconds of the command with its children and, for Dask, of the scheduler and of each
worker (``psutil``, over the job); the workers' resident memory once the job is over; the cells'
evolution seconds. Both ways must give the same results (every cell's summary, generations and best
program, timings and cache counters aside).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil
from _common import extract, machine

from brainprog.paths import experiments_dir, shared_data_dir
from brainprog.protocol.results import ResultsFolder

DASK = Path(sys.executable).with_name("dask")
BRAINPROG = Path(sys.executable).with_name("brainprog")
ENV = dict(os.environ, OMP_NUM_THREADS="1")
DEFAULT_REFERENCE = "e6a2e4c"


def write_config(folder: Path, *, folds: int, runs: int, generations: int, scheduler_file: Path | None) -> Path:
    """horse_5fold reduced to ``folds`` x ``runs`` and ``generations``, on Dask when ``scheduler_file`` is given."""
    base = experiments_dir() / "horse_5fold.toml"
    text = base.read_text()
    text = text.replace('"{shared}', f'"{shared_data_dir()}')
    text = text.replace('"../data/', f'"{base.parent.parent / "data"}/')
    text = text.replace("runs_per_fold = 6", f"runs_per_fold = {runs}\ntest_folds = {list(range(folds))}")
    text = text.replace("generations = 30", f"generations = {generations}")
    if scheduler_file is not None:
        text += f'\n[cluster]\nbackend = "dask"\nscheduler_file = "{scheduler_file}"\n'
    path = folder / ("dask.toml" if scheduler_file else "local.toml")
    path.write_text(text)
    return path


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def process_cpu(process: psutil.Process) -> float:
    times = process.cpu_times()
    return times.user + times.system


class Cluster:
    """A scheduler and two one-thread workers on 127.0.0.1 (no nanny)."""

    def __init__(self, folder: Path, env: dict):
        folder.mkdir()
        self.file = folder / "scheduler.json"
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "cwd": folder}
        start = lambda *args: subprocess.Popen([str(DASK), *map(str, args)], **quiet)  # noqa: E731
        self.scheduler = start("scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", self.file)
        while not self.file.exists():
            time.sleep(0.05)
        self.workers = [
            start("worker", "--scheduler-file", self.file, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1")
            for _ in range(2)
        ]
        from distributed import Client

        with Client(scheduler_file=str(self.file), set_as_default=False) as client:
            client.wait_for_workers(2, timeout=120)
        self.handles = {"scheduler": psutil.Process(self.scheduler.pid)}
        self.handles |= {f"worker {k}": psutil.Process(w.pid) for k, w in enumerate(self.workers)}

    def cpu(self) -> dict:
        return {name: process_cpu(handle) for name, handle in self.handles.items()}

    def rss_mib(self) -> list:
        return [round(self.handles[f"worker {k}"].memory_info().rss / 2**20) for k in range(2)]

    def stop(self):
        for process in (*self.workers, self.scheduler):
            process.kill()
            process.wait(10)


def run_job(config: Path, out: Path, *, jobs: int, cluster: Cluster | None, env: dict) -> dict:
    """One ``brainprog evolve``: wall and CPU seconds, the cells' evolution seconds, its outcome."""
    command = [str(BRAINPROG), "evolve", str(config), "--out", str(out), "--quiet", "--jobs", str(jobs)]
    before, cluster_before = children_cpu(), cluster.cpu() if cluster else {}
    started = time.perf_counter()
    done = subprocess.run(command, env=env, cwd=out.parent, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{done.stderr[-3000:]}")
    row = {"wall": wall, "command cpu": children_cpu() - before}
    if cluster is not None:
        row |= {name: seconds - cluster_before[name] for name, seconds in cluster.cpu().items()}
        time.sleep(1.0)
        row["rss"] = cluster.rss_mib()
    row["cpu"] = sum(value for key, value in row.items() if key not in ("wall", "rss"))
    summaries = [json.loads(p.read_text()) for p in sorted(out.glob("fold*/run*/summary.json"))]
    row["evolution"] = sum(s["evolution_seconds"] for s in summaries)
    row["outcome"] = ResultsFolder(out).decisions()
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--folds", type=int, default=2)
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--reference", default=DEFAULT_REFERENCE, help="commit whose Dask backend runs beside")
    args = parser.parse_args()
    print(f"# {machine()}; load average at start {os.getloadavg()[0]:.1f}", flush=True)
    shape = {"folds": args.folds, "runs": args.runs, "generations": args.generations}
    print(f"# horse_5fold, {args.folds} folds x {args.runs} runs, {args.generations} generations", flush=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="brainprog-dask-job-") as scratch:
        scratch = Path(scratch)
        reference = dict(ENV, PYTHONPATH=str(extract(args.reference, scratch)))
        ways = {
            "local --jobs 2": ENV,
            f"dask {args.reference}": reference,
            f"dask {args.reference}, no profiler": dict(reference, DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED="False"),
            "dask this checkout": ENV,
        }
        for repeat in range(args.repeats):
            for n, (way, env) in enumerate(ways.items()):
                folder = scratch / f"{repeat}-{n}"
                folder.mkdir()
                cluster = Cluster(folder / "cluster", env) if way.startswith("dask") else None
                try:
                    config = write_config(folder, **shape, scheduler_file=cluster and cluster.file)
                    row = run_job(config, folder / "out", jobs=2 if cluster is None else 1, cluster=cluster, env=env)
                finally:
                    if cluster is not None:
                        cluster.stop()
                rows.append((repeat, way, row))
                parts = ", ".join(f"{k} {v:.1f}" for k, v in row.items() if k not in ("outcome", "rss", "wall", "cpu"))
                held = f"; workers hold {row['rss']} MiB after" if "rss" in row else ""
                print(f"{repeat}  {way:30s}  wall {row['wall']:7.1f} s  CPU {row['cpu']:7.1f} s  ({parts}){held}",
                      flush=True)  # fmt: skip
    same = len({repr(row["outcome"]) for _, _, row in rows}) == 1
    print(f"same results from every job: {'yes' if same else 'NO'}")
    for key in ("wall", "cpu"):
        best = {way: min(r[key] for _, w, r in rows if w == way) for way in ways}
        local = best.pop("local --jobs 2")
        ratios = ", ".join(f"{way} {seconds:.1f} s ({seconds / local:.3f}x)" for way, seconds in best.items())
        print(f"best {key}: local --jobs 2 {local:.1f} s; {ratios}")
    for repeat in range(args.repeats):
        local, *dask = (r["wall"] for k, _, r in rows if k == repeat)
        print(f"repeat {repeat}: dask / local wall = " + ", ".join(f"{d / local:.3f}" for d in dask))
    print(f"load average at end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
