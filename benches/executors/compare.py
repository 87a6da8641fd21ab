"""A sweep of 8 members on a 2-worker Dask LocalCluster (one thread a worker, through the run
cache, fresh each time) against `vibrobed sweep` of the same members on 2 threads, alternated,
REPS times each; prints every time and the medians. Usage, from the repository's root after
`cargo build --release` and `pip install ./python "dask[distributed]"`:

    python benches/executors/compare.py [REPS]

The cluster is started once, before the timings (its start is printed apart)."""

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import vibrobed
from dask.distributed import Client, LocalCluster

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("VIBROBED_BIN", ROOT / "target" / "release" / "vibrobed"))
SCENARIO = ROOT / "scenarios" / "mixture-c-200-45hz-g2.25.toml"
FREQ, GAMMA, REPLICAS, DURATION = "30:45:15", "2:3:1", 2, 0.5
REPS = int(sys.argv[1]) if len(sys.argv) > 1 else 3


def cli(out):
    t = time.perf_counter()
    subprocess.run([str(BIN), "sweep", str(SCENARIO), "--frequency", FREQ, "--gamma", GAMMA,
                    "--replicas", str(REPLICAS), "--duration", str(DURATION), "--backend",
                    "cpu", "--threads", "2", "--quiet", "--out", str(out)], check=True)
    return time.perf_counter() - t


def dask(ex, work, k):
    t = time.perf_counter()
    vibrobed.sweep(SCENARIO, frequency=FREQ, gamma=GAMMA, replicas=REPLICAS, duration=DURATION,
                   executor=ex, cache=work / f"cache{k}", out=work / f"dask{k}")
    return time.perf_counter() - t


def main():
    work = Path(tempfile.mkdtemp(prefix="vibrobed-executors-"))
    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        print(f"cluster of 2 workers started in {time.perf_counter() - t0:.1f} s", flush=True)
        ex = client.get_executor()
        times = {"cli": [], "dask": []}
        for k in range(REPS):
            times["cli"].append(cli(work / f"cli{k}"))
            times["dask"].append(dask(ex, work, k))
            print(f"rep {k + 1}: CLI {times['cli'][-1]:.2f} s, Dask {times['dask'][-1]:.2f} s",
                  flush=True)
    same = all((work / f"cli{k}" / "sweep.csv").read_text()
               == (work / f"dask{k}" / "sweep.csv").read_text() for k in range(REPS))
    c, d = statistics.median(times["cli"]), statistics.median(times["dask"])
    print(f"8 members ({SCENARIO.stem}, f {FREQ} Hz, Γ {GAMMA}, {REPLICAS} replicas, "
          f"{DURATION} s): CLI sweep on 2 threads median {c:.2f} s, Dask LocalCluster of 2 "
          f"workers median {d:.2f} s over {REPS} reps: ratio {d / c:.3f}; "
          f"the tables {'identical' if same else 'DIFFER'}")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
