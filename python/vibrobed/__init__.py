"""vibrobed from Python: vertically vibrated particle beds with interstitial air.

    import vibrobed
    s = vibrobed.Scenario.load("scenarios/mixture-a.toml")
    s.vibration.frequency = 40.0            # or s.set("vibration.frequency", 40.0)
    sim = vibrobed.Simulation(s, backend="cpu")
    sim.settle(); sim.advance(0.1)
    delta = sim.series()["segregation_index"]

Units are SI throughout (m, s, kg, Pa), as in the scenario files. A scenario or an argument
that the command-line tool would refuse raises ValueError with its message, naming the
field; a run that fails (an overflow, a health check) raises RuntimeError. The engine steps
with the GIL released; Ctrl-C raises KeyboardInterrupt with the simulation kept where it had
got to, so it can go on.
"""

import json as _json
import os as _os
from pathlib import Path as _Path

import numpy as _np

from . import _native

__version__ = _native.__version__

__all__ = ["Scenario", "Simulation", "Run", "read_run", "sweep", "run_many", "cache_folder",
           "report_jobs", "run_report_jobs", "__version__"]


def _table(columns, **attrs):
    """A dict of equal-length columns as a pandas DataFrame when pandas is installed (`attrs`
    in its .attrs), else the dict of numpy arrays."""
    try:
        import pandas
    except ImportError:
        return {k: _np.asarray(v) for k, v in columns.items()}
    frame = pandas.DataFrame({k: _np.asarray(v) for k, v in columns.items()})
    frame.attrs.update(attrs)
    return frame


class _Progress:
    """A one-line progress bar on sys.stderr, tqdm-style, redrawn at most ten times a second
    and always at the end: `enabled` None draws it where sys.stderr is a terminal."""

    def __init__(self, what, enabled):
        import sys
        import time

        self._out = sys.stderr
        self._clock = time.monotonic
        if enabled is None:
            isatty = getattr(self._out, "isatty", None)
            enabled = bool(isatty and isatty())
        self.enabled = bool(enabled)
        self._what = what
        self._start = self._clock()
        self._drawn = None

    def __call__(self, done, total):
        if not self.enabled:
            return
        now = self._clock()
        if done < total and self._drawn is not None and now - self._drawn < 0.1:
            return
        self._drawn = now
        share = done / total if total else 1.0
        filled = int(round(30 * share))
        spent = now - self._start
        eta = f", ETA {spent / share - spent:.0f} s" if 0 < share < 1 else ""
        self._out.write(
            f"\r{'#' * filled}{'.' * (30 - filled)} {100 * share:5.1f} % of "
            f"{total} {self._what} | {spent:.1f} s{eta}   "
        )
        if done >= total:
            self._out.write("\n")
        self._out.flush()


class _Table:
    """Attribute access to a table of a scenario: `scenario.vibration.frequency`."""

    __slots__ = ("_scenario", "_prefix")

    def __init__(self, scenario, prefix):
        object.__setattr__(self, "_scenario", scenario)
        object.__setattr__(self, "_prefix", prefix)

    def __getattr__(self, name):
        return self._scenario.get(self._prefix + name)

    def __setattr__(self, name, value):
        self._scenario.set(self._prefix + name, value)

    def __repr__(self):
        return f"<scenario table {self._prefix[:-1]}: {self._scenario.get(self._prefix[:-1])}>"


class Scenario:
    """A scenario: the fields of a scenario file (TOML), validated as `vibrobed check` does.

    Fields are read and changed by their dotted names, as in the file
    (`scenario.get("vibration.frequency")`, `scenario.set("vibration.frequency", 40.0)`) or
    as attributes (`scenario.vibration.frequency = 40.0`); a change that makes the scenario
    invalid raises ValueError naming the field and leaves the scenario as it was.
    """

    __slots__ = ("_native",)

    def __init__(self, native):
        object.__setattr__(self, "_native", native)

    @staticmethod
    def load(path):
        """Reads and validates a scenario file."""
        return Scenario(_native.Scenario.load(_os.fspath(path)))

    @staticmethod
    def from_toml(text):
        """Reads and validates a scenario from TOML text."""
        return Scenario(_native.Scenario.from_toml(text))

    def set(self, key, value):
        """Sets the field `key` ("vibration.frequency") to `value`; returns the scenario."""
        if isinstance(value, tuple):
            value = list(value)
        self._native.set(key, value)
        return self

    def get(self, key):
        """The field `key` (a number, a string, a list, or a dict for a table)."""
        return _json.loads(self._native.get_json(key))

    def check(self):
        """The derived quantities, as a dict (units in the keys, as in run.json's
        "derived"): omega_rad_per_s, amplitude_m, gamma, delta_t_s, delta_t_limit_s,
        steps_per_second, species_counts, species_masses_kg, contact_time_min_s, grid,
        cell_m."""
        return _json.loads(self._native.check_json())

    def report(self):
        """`vibrobed check`'s report, as text."""
        return self._native.report()

    def to_toml(self):
        """The scenario as TOML text."""
        return self._native.to_toml()

    def save(self, path):
        """Writes the scenario as a TOML file `vibrobed run` reads."""
        _Path(path).write_text(self.to_toml())

    def to_dict(self):
        """The whole scenario as a dict."""
        return _json.loads(self._native.to_json())

    def copy(self):
        return Scenario.from_toml(self.to_toml())

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            value = self.get(name)
        except KeyError:
            raise AttributeError(f"the scenario has no field {name!r}") from None
        return _Table(self, name + ".") if isinstance(value, dict) else value

    def __setattr__(self, name, value):
        self.set(name, value)

    def __repr__(self):
        d = self.to_dict()
        return f"<vibrobed.Scenario {d.get('description', '')!r}>"


class Simulation:
    """A bed filled as `vibrobed run` fills it, on `backend` ("auto": a GPU when there is
    one, "gpu", "cpu"); `adapter` picks a GPU by name, `gpu_step` its executor ("auto",
    "fused", "passes") and `gpu_workgroup` the fused step's workgroup (64 to 1024; None: 256);
    `threads` the CPU threads it runs on (None: one per logical CPU, or RAYON_NUM_THREADS).
    The results do not depend on the workgroup or the threads."""

    def __init__(self, scenario, backend="auto", adapter=None, gpu_step="auto",
                 gpu_workgroup=None, threads=None):
        if not isinstance(scenario, Scenario):
            scenario = Scenario.load(scenario)
        self.scenario = scenario.copy()
        self._native = _native.Simulation(scenario._native, backend, adapter, gpu_step,
                                          gpu_workgroup, threads)

    @property
    def threads(self):
        """The CPU threads the simulation runs on."""
        return self._native.threads

    def settle(self):
        """Settles the fill with the base at rest; returns the settling time, s."""
        return self._native.settle()

    def advance(self, seconds=None, steps=None, progress=None):
        """Shakes the bed for `seconds` (or `steps` steps), settling it first if need be;
        returns the time since the shaking began, s. A series row is taken every
        `output.series_interval`. `progress`: a bar of the steps on sys.stderr (None, the
        default: where it is a terminal; True: always; False: never)."""
        bar = _Progress("steps", progress)
        return self._native.advance(seconds, steps, bar if bar.enabled else None)

    @property
    def time(self):
        """Time since the shaking began, s."""
        return self._native.time

    @property
    def step(self):
        """Steps since the shaking began."""
        return self._native.step

    @property
    def delta_t(self):
        """The time step, s."""
        return self._native.delta_t

    @property
    def settle_time(self):
        """How long the bed settled, s (None before settling)."""
        return self._native.settle_time

    @property
    def device(self):
        """(backend, device in words, GPU executor or None)."""
        return self._native.device

    def state(self):
        """The particles now: a dict of numpy arrays x, z (centres, m, lab frame), vx, vz
        (m/s), angle (rad), omega (rad/s), radius (m), species (index into the scenario's
        species), and t (s) and base_z (m)."""
        return self._native.state()

    def gas(self):
        """The gas grid now: a dict of (nz, nx) arrays eps (void fraction), p (gauge
        pressure, Pa), ux, uz (gas velocity in the container's frame, m/s), row 0 at the
        base, and h (the cell size, m); None in vacuum."""
        return self._native.gas()

    def series(self):
        """The series rows taken so far, columns as in series.csv (t in s, base_z in m,
        kinetic_energy in J, bed_height in m, z_mean_<species> in m, segregation_index,
        base_force in N, tracer_x/z in m, pressure_under_bed in Pa, gas_residual in 1/s):
        a pandas DataFrame when pandas is installed, else a dict of numpy arrays."""
        return _table(self._native.series())

    def __repr__(self):
        backend, device, executor = self.device
        return f"<vibrobed.Simulation t = {self.time:.6f} s on {device}>"


class _Lazy:
    """Files of a run read when asked for: `files[k]` (or a slice) is `read(path)`."""

    def __init__(self, files, read):
        self._files = files
        self._read = read

    def __len__(self):
        return len(self._files)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        return self._read(_os.fspath(self._files[k]))

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    @property
    def files(self):
        return list(self._files)


def _read_snapshot(path, counts=None):
    """A snapshot file as a dict of particle arrays (as Simulation.state()) with t, step and
    base_z; with `counts` (the run's particle and species counts) a snapshot that is not whole
    (a row missing or extra, a species out of range, a radius not finite and positive) raises
    ValueError naming the file."""
    t, step, base_z, arrays = _native.read_snapshot(path, counts)
    arrays.update(t=t, step=step, base_z=base_z)
    return arrays


def _read_info(path):
    """run.json as a dict; one that is not a JSON object raises ValueError naming the file."""
    try:
        info = _json.loads(path.read_text())
    except ValueError as e:  # a JSONDecodeError, or bytes that are not UTF-8
        raise ValueError(f"{path}: not JSON ({e})") from None
    if not isinstance(info, dict):
        raise ValueError(f"{path}: not a run's run.json (a JSON {type(info).__name__}, not an object)")
    return info


class Run:
    """A run's output folder: `series` (a DataFrame with pandas, else a dict of arrays),
    `snapshots` (dicts of particle arrays, as Simulation.state(), with t, step and base_z, in
    the order of their steps; a snapshot that is not whole raises ValueError naming it) and
    `gas` (dicts of (nz, nx) arrays, as Simulation.gas()), both read when asked for, `info` (run.json as a dict, None when absent) and
    `scenario`."""

    def __init__(self, path):
        self.path = _Path(path)
        if not self.path.is_dir():
            raise ValueError(f"{self.path}: no such folder (give a run's output folder)")
        info = self.path / "run.json"
        self.info = _read_info(info) if info.exists() else None
        counts = _native.run_counts(_os.fspath(self.path))
        files = _native.snapshot_files(_os.fspath(self.path))
        self.snapshots = _Lazy([snap for snap, _ in files], lambda path: _read_snapshot(path, counts))
        grids = [gas for _, gas in files if gas is not None]
        shape = _native.run_gas_shape(_os.fspath(self.path)) if grids else None
        if shape:
            nx, nz = shape
            self.gas = _Lazy(grids, lambda path: _native.read_gas(path, nx, nz))
        else:
            self.gas = _Lazy([], None)
        self._series = None

    @property
    def series(self):
        if self._series is None:
            self._series = _table(_native.read_series(_os.fspath(self.path)))
        return self._series

    @property
    def scenario(self):
        return Scenario(_native.run_scenario(_os.fspath(self.path)))

    def analysis(self):
        """The seed's phenomena measured from the run's records, as `vibrobed analyze` does:
        writes analysis.json and analysis/ (pictures) into the run's folder and returns the
        same dict (keys segregation, intensity_of_segregation, profile, convection, surface,
        flight, and chambers with partitions, gas with air; docs/analysis.md). The run needs
        output.strobe = true; a missing record raises ValueError naming it."""
        import json as _json

        return _json.loads(_native.analyze(_os.fspath(self.path)))

    def __repr__(self):
        status = self.info.get("status") if self.info else "no run.json"
        return f"<vibrobed.Run {self.path} ({status}, {len(self.snapshots)} snapshots)>"


def read_run(path):
    """A run's output folder (`vibrobed run … --out DIR`) as a Run."""
    return Run(path)


def _values(name, v):
    """A list of values from a list, a number, or "START:STOP:STEP" (read as the CLI reads
    its --frequency and --gamma)."""
    if isinstance(v, str):
        return _native.parse_range(name, v)
    if isinstance(v, (int, float)):
        return [float(v)]
    return [float(x) for x in v]


def sweep(scenario, frequency, gamma, replicas=1, duration=None, backend="cpu",
          threads=None, out=None, overwrite=False, progress=None, executor=None, cache=None):
    """A phase diagram, as `vibrobed sweep` runs it: every (frequency in Hz, Γ) point
    `replicas` times. `frequency` and `gamma` are lists, numbers or "START:STOP:STEP";
    `duration` (s) replaces the scenario's; `out` (a folder) receives sweep.csv and
    phase-diagram.png/.svg, as `vibrobed sweep --out` does: a folder holding the same sweep
    goes on from the members in its sweep.csv, one holding another sweep raises ValueError
    unless `overwrite`. `replicas` and `threads` (members run at once on the CPU; default one
    per logical CPU) are whole numbers from 1. Returns the table (a DataFrame with pandas, else a dict of
    arrays): frequency, gamma, replica, seed, settle_time, final_segregation, mean_segregation,
    enrichment_bottom/middle/top, state (sweep.csv's columns) and reason. `progress`: a bar of the members' shaking on
    sys.stderr (None, the default: where it is a terminal; True: always; False: never).

    `executor` (any concurrent.futures.Executor: a ProcessPoolExecutor, Dask's
    `Client.get_executor()`, submitit's for Slurm) runs each member as a task: a `vibrobed
    run` on one CPU thread into its folder in the run cache (`cache`, default
    `cache_folder()`), from which a finished member is read, not run again; giving `cache`
    alone runs the members here through the cache, side by side on `threads` as the
    in-process sweep does. The table is the
    same, to the last digit, as the in-process sweep's; with pandas its `attrs["members_run"]`
    counts the members that ran (the others came from the cache) and `attrs["why_run"]`
    says for each member in the table's order why it ran ("not in the cache", or what was
    wrong with its folder) or None where it was read."""
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario)
    if executor is not None or cache is not None:
        base, members = _native.sweep_plan(
            scenario._native,
            _values("frequency", frequency),
            _values("gamma", gamma),
            replicas,
            duration,
            None if out is None else _os.fspath(out),
            overwrite,
        )
        bar = _Progress("members", progress)
        done = _through_cache([(base, m) for m in members], executor, cache, bar, threads)
        cols = _native.sweep_table(members, [row for row, _ in done],
                                   None if out is None else _os.fspath(out))
        why = [w for _, w in done]
        return _table(cols, members_run=sum(w is not None for w in why), why_run=why)
    bar = _Progress("member-steps", progress)
    cols = _native.sweep(
        scenario._native,
        _values("frequency", frequency),
        _values("gamma", gamma),
        replicas,
        duration,
        backend,
        threads,
        None if out is None else _os.fspath(out),
        overwrite,
        bar if bar.enabled else None,
    )
    return _table(cols)


def cache_folder():
    """Where the run cache of `sweep(executor=…)` and `run_many` lives unless told:
    $VIBROBED_CACHE, else $XDG_CACHE_HOME/vibrobed/runs, else ~/.cache/vibrobed/runs. Each
    member is a `vibrobed run` folder named NAME-HASH (the hash of its scenario as run and of
    the engine's version); delete the folder, or any member's, to run them again."""
    env = _os.environ.get("VIBROBED_CACHE")
    if env:
        return _Path(env)
    base = _os.environ.get("XDG_CACHE_HOME") or _Path.home() / ".cache"
    return _Path(base) / "vibrobed" / "runs"


def _run_member(base, member, cache, threads=1):
    """One member through the run cache: (its sweep.csv row, why it ran in words or None
    where it was read from the cache). What an
    executor's task calls: importable by name in a worker process."""
    from . import _native as native

    return native.run_member(base, member, cache, threads)


def _map(task, argss, executor, bar, threads=None, key=None):
    """`task(*args)` for every `args` of `argss`, on `executor`, or where it is None here, as
    a sweep runs its members (`task(*args, threads=k)` side by side: one a CPU thread where
    there are at least as many as `threads`, None: one per logical CPU; otherwise the threads
    shared among them); `bar` told as each ends: the results in `argss`' order. Calls of the
    same `key(*args)` (None: every call its own) run once, each repeat given its result:
    two runs into one folder at once would collide."""
    firsts, slot = [], []
    seen = {}
    for args in argss:
        k = object() if key is None else key(*args)
        if k not in seen:
            seen[k] = len(firsts)
            firsts.append(args)
        slot.append(seen[k])
    n = len(firsts)
    pool = None
    if executor is None:
        # checked before the bar is drawn: a bad `threads` raises ValueError
        at_once, each = _native.members_at_once(max(n, 1), threads)
    bar(0, n)
    done = [None] * n
    try:
        from concurrent.futures import FIRST_EXCEPTION, wait

        if executor is None:
            from concurrent.futures import ThreadPoolExecutor

            # the runs release the GIL: threads of this process run them side by side
            pool = ThreadPoolExecutor(max_workers=at_once)
            futures = [pool.submit(task, *args, threads=each) for args in firsts]
        else:
            # Dask's executor names a task by its function and arguments and hands an
            # earlier call's result back for the same ones, without running it: each call's
            # own token
            import uuid

            call = uuid.uuid4().hex
            futures = [executor.submit(_task, call, task, *args) for args in firsts]
        where = {f: k for k, f in enumerate(futures)}
        left = set(futures)
        while left:
            ended, left = wait(left, return_when=FIRST_EXCEPTION)
            for f in ended:
                # the first task that raised ends the call (the others are not waited for)
                done[where[f]] = f.result()
            bar(n - len(left), n)
    except BaseException:
        if pool is not None:
            # the runs under way stop where they next look (as at Ctrl-C in a sweep); those
            # not begun are not begun
            _native.stop_runs(True)
            pool.shutdown(wait=True, cancel_futures=True)
            _native.stop_runs(False)
        raise
    if pool is not None:
        pool.shutdown(wait=True)
    return [done[k] for k in slot]


def _task(call, task, *args):
    """`task(*args)`, as one of the tasks of the call `call` (a token that keeps two calls'
    tasks apart where an executor would take them for the same)."""
    return task(*args)


def _through_cache(tasks, executor, cache, bar, threads=None):
    """Every (base TOML, member JSON) of `tasks` through the cache, on `executor` (None:
    here, side by side on `threads` CPU threads, as `_map` says): [(row, why it ran or
    None)] in the tasks' order."""
    cache = _os.fspath(cache_folder() if cache is None else cache)
    done = _map(_run_member, [(base, member, cache) for base, member in tasks], executor, bar,
                threads, key=lambda base, member, cache: (base, member))
    # a repeat of a task is read from the cache its first run filled
    out, seen = [], set()
    for (base, member), (row, why) in zip(tasks, done):
        out.append((row, why if (base, member) not in seen else None))
        seen.add((base, member))
    return out


def run_many(runs, executor=None, cache=None, progress=None, threads=None):
    """Runs each of `runs` — a Scenario (or a scenario file), or a tuple (scenario, seed,
    duration) with either None for the scenario's own — as `vibrobed run` into its folder of
    the run cache (`cache`, default `cache_folder()`), on `executor` (any
    concurrent.futures.Executor, one CPU thread a run; None: here, side by side as a sweep
    runs its members: one run a CPU thread of `threads`, default one per logical CPU, or
    where there are fewer runs the threads shared among them); a run the cache holds
    finished is read, not run again. Returns the table of sweep.csv's columns, one row per
    run in the order given, with `ran` (False: from the cache), `why_run` (why it ran, in
    words: "not in the cache" or what was wrong with its folder; None: read) and `folder` (the run's
    folder, for `read_run`). The scenario must give its vibration by Γ."""
    tasks = []
    for item in runs:
        scen, seed, duration = (item if isinstance(item, tuple) else (item, None, None))
        if not isinstance(scen, Scenario):
            scen = Scenario.load(scen)
        if seed is not None:
            scen = scen.copy()
            scen.set("seed", seed)
        gamma = scen.get("vibration.gamma")
        if gamma is None:
            raise ValueError("run_many: give the scenario's vibration by gamma (Γ), not amplitude")
        base, members = _native.sweep_plan(
            scen._native, [scen.get("vibration.frequency")], [gamma], 1, duration)
        tasks.append((base, members[0]))
    bar = _Progress("runs", progress)
    done = _through_cache(tasks, executor, cache, bar, threads)
    cache = cache_folder() if cache is None else _Path(cache)
    columns = {}
    for (base, member), (row, why) in zip(tasks, done):
        one = _native.sweep_table([member], [row])
        for k, v in one.items():
            columns.setdefault(k, []).extend(v)
        columns.setdefault("ran", []).append(why is not None)
        columns.setdefault("why_run", []).append(why)
        columns.setdefault("folder", []).append(
            _os.fspath(cache / _native.cache_name(base, member)))
    return _table(columns)


def report_jobs(cases, seeds, jobs, scenarios="scenarios"):
    """The runs `vibrobed report CASES` still lacks for `seeds` seeds of every paper case and
    its vacuum twin, as `vibrobed report CASES --seeds N --emit-jobs JOBS` finds them (and
    writes jobs.txt, report.slurm and points/ into `jobs`): a list of dicts, each `resume`
    (go on from its checkpoint) or a scenario file `point` to start, its `duration` (s) and its
    folder `out` in CASES. Finished and failed runs are kept as they are."""
    return _native.report_jobs(_os.fspath(cases), seeds, _os.fspath(jobs), _os.fspath(scenarios))


def _run_report_job(job, threads=1):
    """One job of `report_jobs`, here on `threads` CPU threads: "finished" or "failed:
    REASON". What an executor's task calls."""
    from . import _native as native

    return native.run_report_job(job["point"], job["duration"], job["out"], threads)


def run_report_jobs(jobs, executor=None, progress=None, threads=None):
    """Runs `report_jobs`'s jobs, each with a checkpoint every simulated second, on
    `executor` (any concurrent.futures.Executor, one CPU thread a job; None: here, side by
    side as `run_many` runs them on `threads`);
    returns each job's outcome ("finished", or "failed: REASON" for a run the health checks
    stopped, a result the report keeps). Then `vibrobed report CASES` judges them."""
    return _map(_run_report_job, [(dict(job),) for job in jobs], executor,
                _Progress("runs", progress), threads, key=lambda job: _os.fspath(job["out"]))
