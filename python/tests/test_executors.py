"""Sweeps spread over other processes: a Dask LocalCluster, a process pool, the run cache.

Each member runs as `vibrobed run` into its folder of the cache; the table must be the
in-process sweep's to the last digit, a finished member is read from the cache and not run
again, and a member whose worker is killed runs again on another."""

import os
import shutil
import signal
import threading
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from pathlib import Path

import pytest

import vibrobed

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "scenarios" / "mixture-c-200-45hz-g2.25.toml"
ARGS = dict(frequency=[30.0], gamma="2:3:1", replicas=2, duration=0.05)
CASES_OF_THE_REPORT = [
    "mixture-a", "mixture-a-20hz-g2.0", "mixture-a-30hz-g3.0", "mixture-a-40hz-g4.0",
    "mixture-b-30hz-g3.0", "mixture-c-200-45hz-g2.25", "mixture-c-600-45hz-g2.25",
    "mixture-c-600-9hz-g2.0", "partition-cell-45hz-g2.25", "table2-1000-6.3hz-g1.6",
    "table2-1000-7.0hz-g2.0", "table2-600-6.3hz-g1.6", "table2-600-7.0hz-g2.0",
]


def small():
    return vibrobed.Scenario.load(SMALL).set("settle.max_time", 0.02)


@pytest.fixture
def scratch(tmp_path):
    return tmp_path


def in_process(scratch):
    vibrobed.sweep(small(), out=scratch / "in", threads=1, **ARGS)
    return (scratch / "in" / "sweep.csv").read_text()


def test_a_sweep_on_a_dask_cluster_is_the_in_process_sweep_and_the_cache_runs_nothing_twice(
        scratch):
    distributed = pytest.importorskip("distributed")
    want = in_process(scratch)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        ex = client.get_executor()
        first = vibrobed.sweep(small(), executor=ex, cache=scratch / "cache", out=scratch / "d1",
                               **ARGS)
        again = vibrobed.sweep(small(), executor=ex, cache=scratch / "cache", out=scratch / "d2",
                               **ARGS)
    got = (scratch / "d1" / "sweep.csv").read_text()
    print(f"in-process sweep.csv:\n{want}dask's:\n{got}"
          f"members run: {first.attrs['members_run']}, then {again.attrs['members_run']} "
          f"({again.attrs['why_run']})")
    assert got == want, "the cluster's table differs from the in-process one"
    assert (scratch / "d2" / "sweep.csv").read_text() == want
    assert first.attrs["members_run"] == 4
    assert again.attrs["members_run"] == 0, "a second call ran members the cache holds"
    assert again.attrs["why_run"] == [None] * 4
    folders = sorted(p.name for p in (scratch / "cache").iterdir())
    print(f"cache: {folders}")
    assert len(folders) == 4 and all(f.startswith("f30-g") for f in folders)


class Memoizing(Executor):
    """Runs each task here, once per function and arguments: a later submit of the same
    hands back the first one's future, as Dask's executor does with its pure tasks."""

    def __init__(self):
        self.futures = {}

    def submit(self, fn, *args):
        key = (fn, args)
        if key not in self.futures:
            f = Future()
            f.set_result(fn(*args))
            self.futures[key] = f
        return self.futures[key]


def test_an_executor_that_keeps_results_by_arguments_still_runs_a_deleted_member(scratch):
    ex = Memoizing()
    first = vibrobed.sweep(small(), executor=ex, cache=scratch / "cache", **ARGS)
    gone = sorted((scratch / "cache").iterdir())[2]
    shutil.rmtree(gone)
    again = vibrobed.sweep(small(), executor=ex, cache=scratch / "cache", **ARGS)
    print(f"deleted {gone.name}; members run: {first.attrs['members_run']}, then "
          f"{again.attrs['members_run']} ({again.attrs['why_run']})")
    assert first.attrs["members_run"] == 4
    assert again.attrs["why_run"] == [None, None, "not in the cache", None]
    assert (gone / "run.json").exists()


def test_a_process_pool_gives_the_same_table_and_a_torn_member_runs_again(scratch):
    want = in_process(scratch)
    with ProcessPoolExecutor(max_workers=2) as ex:
        t = vibrobed.sweep(small(), executor=ex, cache=scratch / "cache", out=scratch / "p",
                           **ARGS)
    assert (scratch / "p" / "sweep.csv").read_text() == want
    assert t.attrs["members_run"] == 4
    # a member's run torn (its run.json says running, as a killed job leaves it): run again
    torn = sorted((scratch / "cache").iterdir())[1]
    run_json = torn / "run.json"
    run_json.write_text(run_json.read_text().replace('"finished"', '"running"'))
    t = vibrobed.sweep(small(), cache=scratch / "cache", out=scratch / "p2", **ARGS)
    print(f"after tearing {torn.name}: {t.attrs['members_run']} member(s) ran")
    assert t.attrs["members_run"] == 1
    assert (scratch / "p2" / "sweep.csv").read_text() == want


def test_a_member_whose_dask_worker_is_killed_runs_again(scratch):
    distributed = pytest.importorskip("distributed")
    args = dict(ARGS, replicas=1, duration=0.3)
    want_dir = scratch / "in"
    vibrobed.sweep(small(), out=want_dir, threads=1, **args)
    want = (want_dir / "sweep.csv").read_text()
    cache = scratch / "cache"
    cache.mkdir()
    killed = {}

    def kill_the_first_member_running():
        # the event: a member's folder whose lock names its writer's pid (a run under way)
        while not killed:
            for lock in cache.glob("*/.lock"):
                text = lock.read_text().split()
                if len(text) > 1 and text[0] == "pid" and text[1].isdigit():
                    pid = int(text[1])
                    if pid != os.getpid():
                        os.kill(pid, signal.SIGKILL)
                        killed[lock.parent.name] = pid
                        return
            threading.Event().wait(0.01)

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        watcher = threading.Thread(target=kill_the_first_member_running, daemon=True)
        watcher.start()
        t = vibrobed.sweep(small(), executor=client.get_executor(), cache=cache,
                           out=scratch / "d", **args)
        watcher.join(timeout=1)
    print(f"killed the worker {killed} mid-run; members run: {t.attrs['members_run']}")
    assert killed, "no member was seen running"
    assert (scratch / "d" / "sweep.csv").read_text() == want
    name = next(iter(killed))
    assert '"finished"' in (cache / name / "run.json").read_text()


def test_run_many_reads_what_the_cache_holds(scratch):
    runs = [(small(), 1, 0.03), (small(), 2, 0.03)]
    first = vibrobed.run_many(runs, cache=scratch / "cache")
    with ProcessPoolExecutor(max_workers=2) as ex:
        again = vibrobed.run_many(runs, executor=ex, cache=scratch / "cache")
    print(first[["seed", "final_segregation", "ran"]], again[["seed", "ran"]])
    assert list(first["ran"]) == [True, True] and list(again["ran"]) == [False, False]
    assert list(first["seed"]) == [1, 2]
    assert list(first["final_segregation"]) == list(again["final_segregation"])
    run = vibrobed.read_run(first["folder"][0])
    assert len(run.series["t"]) > 0


def test_the_reports_missing_seeds_run_on_an_executor(scratch):
    """`report_jobs` finds what the cases lack (finished and failed runs kept), and
    `run_report_jobs` runs the jobs on a process pool into the cases' folders; asked again,
    nothing is left. The jobs' durations are cut to 10 ms here (the seed's are seconds)."""
    cases = scratch / "cases"
    for case in CASES_OF_THE_REPORT:
        for twin in (case, case + "-vacuum"):
            for name in (twin, twin + ".seed2"):
                (cases / name).mkdir(parents=True)
                status = "failed" if name == "mixture-a-vacuum.seed2" else "finished"
                (cases / name / "run.json").write_text(f'{{"status": "{status}"}}')
    for name in ("table2-600-7.0hz-g2.0.seed2", "table2-600-7.0hz-g2.0-vacuum.seed2"):
        (cases / name / "run.json").unlink()
    jobs = vibrobed.report_jobs(cases, 2, scratch / "jobs", scenarios=ROOT / "scenarios")
    print([(Path(j["out"]).name, j["duration"], j["resume"]) for j in jobs])
    assert sorted(Path(j["out"]).name for j in jobs) == [
        "table2-600-7.0hz-g2.0-vacuum.seed2", "table2-600-7.0hz-g2.0.seed2"]
    assert all(j["duration"] == 5.0 and not j["resume"] for j in jobs)
    assert (scratch / "jobs" / "report.slurm").exists()
    for j in jobs:
        j["duration"] = 0.01
    with ProcessPoolExecutor(max_workers=2) as ex:
        outcomes = vibrobed.run_report_jobs(jobs, executor=ex)
    print(outcomes)
    assert outcomes == ["finished", "finished"]
    for j in jobs:
        run = vibrobed.read_run(j["out"])
        assert run.scenario.get("seed") == 2
        assert '"finished"' in (Path(j["out"]) / "run.json").read_text()
    assert vibrobed.report_jobs(cases, 2, scratch / "jobs", scenarios=ROOT / "scenarios") == []


def test_runs_here_go_side_by_side_as_a_sweeps_members(scratch, monkeypatch):
    """Without an executor the runs go side by side, as a sweep shares its threads out: two
    runs on two threads each have one and meet at a barrier (one after another, the first
    would wait there alone until the barrier broke); one run has both threads; on one
    thread, a pool of one. A repeated run runs once; a task's error reaches the caller. And
    the runs' bytes are the same on 1 and 2 threads, a lone run given both included."""
    import concurrent.futures

    assert vibrobed._native.members_at_once(5, 2) == (2, 1)
    assert vibrobed._native.members_at_once(1, 2) == (1, 2)
    quiet = lambda done, n: None  # noqa: E731
    barrier = threading.Barrier(2, timeout=120)
    given = []

    def meet(k, threads):
        given.append(threads)
        barrier.wait()
        return 10 * k

    assert vibrobed._map(meet, [(1,), (2,)], None, quiet, threads=2) == [10, 20]
    assert vibrobed._map(lambda k, threads: (k, threads), [(7,)], None, quiet, threads=2) \
        == [(7, 2)]
    pools = []

    class Pool(concurrent.futures.ThreadPoolExecutor):
        def __init__(self, max_workers):
            pools.append(max_workers)
            super().__init__(max_workers=max_workers)

    monkeypatch.setattr(concurrent.futures, "ThreadPoolExecutor", Pool)
    calls = []

    def count(k, threads):
        calls.append(k)
        return -k

    assert vibrobed._map(count, [(1,), (2,), (1,), (3,)], None, quiet, threads=1,
                         key=lambda k: k) == [-1, -2, -1, -3]
    print("threads given", given, "pools", pools, "calls", sorted(calls))
    assert given == [1, 1] and pools == [1] and sorted(calls) == [1, 2, 3]

    def fail(k, threads):
        raise ValueError(f"run {k} fails")

    with pytest.raises(ValueError, match="fails"):
        vibrobed._map(fail, [(1,), (2,)], None, quiet, threads=2)
    monkeypatch.undo()
    runs = [(small(), 1, 0.03), (small(), 2, 0.03), (small(), 1, 0.03)]
    one = vibrobed.run_many(runs, cache=scratch / "one", threads=1)
    two = vibrobed.run_many(runs, cache=scratch / "two", threads=2)
    team = vibrobed.run_many(runs[:1], cache=scratch / "team", threads=2)
    print(one[["seed", "final_segregation", "ran"]], two[["seed", "ran"]])
    assert list(two["ran"]) == [True, True, False]
    assert list(two["final_segregation"])[0] == list(two["final_segregation"])[2]
    for a, b in [(one, two), (one, team)]:
        for k in range(len(b["folder"])):
            for name in ("series.csv", "snapshots"):
                pa, pb = Path(a["folder"][k]) / name, Path(b["folder"][k]) / name
                assert pa.exists() == pb.exists()
                if not pa.exists():
                    continue
                if pa.is_dir():
                    assert sorted(p.name for p in pa.iterdir()) == \
                        sorted(p.name for p in pb.iterdir())
                    for p in pa.iterdir():
                        assert p.read_bytes() == (pb / p.name).read_bytes()
                else:
                    assert pa.read_bytes() == pb.read_bytes()


def bed_of(n):
    """Mixture A in vacuum with `n` particles, the cell widened to keep the bed's depth."""
    s = vibrobed.Scenario.load(ROOT / "scenarios" / "mixture-a-vacuum.toml")
    width = s.container.width
    return s.set("particles.count", n).set("container.width", width * n / 1000)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")
def test_a_forked_worker_runs_its_beds_on_threads_of_its_own():
    """A worker forked from a process that has run simulations (a ProcessPoolExecutor's on
    Linux) has the parent's pools but not their threads: its beds run on threads of its own.
    A bed of 2048 particles or more, whose passes go to the process's pool, and any bed of a
    Simulation(threads=2) its parent made, waited for ever in the child before (the child is
    ended by an alarm after 60 s, and the test fails). Mutation-checked: with the per-process
    check taken out of src/host/process.rs the child is ended by its alarm."""
    large = bed_of(2200)
    vibrobed.Simulation(large, backend="cpu").advance(2e-4)
    made = vibrobed.Simulation(bed_of(200), backend="cpu", threads=2)
    made.advance(2e-4)
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.alarm(60)
            vibrobed.Simulation(large, backend="cpu").advance(2e-4)
            made.advance(2e-4)
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    print(f"the child's wait status {status}: exit {os.waitstatus_to_exitcode(status)}")
    assert os.waitstatus_to_exitcode(status) == 0
