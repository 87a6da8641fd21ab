"""The Python package against the simulator: the same scenarios, validation, physics and
files as the command-line tool. Run from the repository's root: `pytest python/tests`.

Tests that compare with the command-line tool use target/release/vibrobed (the README's
test command builds it) or $VIBROBED_BIN, and are skipped, saying why, without it."""

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import vibrobed

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
VACUUM = SCENARIOS / "mixture-a-vacuum.toml"
AIR = SCENARIOS / "mixture-a.toml"
BIN = Path(os.environ.get("VIBROBED_BIN", ROOT / "target" / "release" / "vibrobed"))
needs_cli = pytest.mark.skipif(
    not BIN.exists(), reason=f"no {BIN} (build it with cargo build --release)"
)
ENV = dict(os.environ, XDG_RUNTIME_DIR=os.environ.get("XDG_RUNTIME_DIR", "/tmp"))


def cli(*args):
    """Runs the command-line tool: (exit code, stderr)."""
    p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, env=ENV)
    return p.returncode, p.stderr


@pytest.fixture
def scratch():
    d = Path(tempfile.mkdtemp(prefix="vibrobed-py-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def test_scenario_fields_and_derived_quantities():
    s = vibrobed.Scenario.load(AIR)
    assert s.get("vibration.frequency") == 30.0
    assert s.vibration.gamma == 3.5
    assert s.particles.count == 1000
    d = s.check()
    omega = 2 * math.pi * 30.0
    a = 3.5 * 9.8 / omega**2
    print(f"check(): omega {d['omega_rad_per_s']:.6f} rad/s, A {d['amplitude_m']:.6e} m "
          f"(A = Γ g / ω² = {a:.6e}), Δt {d['delta_t_s']:.3e} s, counts {d['species_counts']}")
    assert abs(d["omega_rad_per_s"] - omega) < 1e-9 * omega
    assert abs(d["amplitude_m"] - a) < 1e-9 * a
    assert d["species_counts"] == [800, 200]
    assert 0 < d["delta_t_s"] < d["delta_t_limit_s"]
    # a change by name and by attribute, each seen by check()
    s.set("vibration.frequency", 40.0)
    assert abs(s.check()["omega_rad_per_s"] - 2 * math.pi * 40.0) < 1e-9
    s.vibration.frequency = 20.0
    assert s.vibration.frequency == 20.0
    # the scenario written out reads back the same
    assert vibrobed.Scenario.from_toml(s.to_toml()).to_dict() == s.to_dict()


@needs_cli
def test_invalid_fields_raise_value_error_with_the_clis_message(scratch):
    s = vibrobed.Scenario.load(VACUUM)
    with pytest.raises(ValueError) as e:
        s.set("vibration.frequency", -5.0)
    print(f"ValueError: {e.value}")
    assert "vibration.frequency = -5" in str(e.value)
    assert s.vibration.frequency == 30.0, "a refused change leaves the scenario as it was"
    # the command-line tool says the same of the same file
    bad = scratch / "bad.toml"
    bad.write_text(VACUUM.read_text().replace("frequency = 30.0", "frequency = -5.0"))
    code, err = cli("check", bad)
    assert code == 1
    line = next(l for l in str(e.value).splitlines() if "vibration.frequency" in l)
    print(f"vibrobed check: {err.strip()}")
    assert line.strip() in err
    with pytest.raises(ValueError, match="frequncy"):
        s.set("vibration.frequncy", 1.0)
    with pytest.raises(ValueError, match="backend"):
        vibrobed.Simulation(s, backend="tpu")
    with pytest.raises(ValueError, match="seconds = -1"):
        vibrobed.Simulation(s, backend="cpu").advance(-1.0)


@needs_cli
def test_a_simulation_gives_what_vibrobed_run_gives(scratch):
    """Settled and shaken from Python, the bed is the bytes `vibrobed run` writes: the last
    snapshot equal bit for bit, the series equal as printed; read_run reads them back."""
    out = scratch / "run"
    code, err = cli("run", VACUUM, "--duration", "0.01", "--backend", "cpu", "--quiet",
                    "--out", out)
    assert code == 0, err
    sim = vibrobed.Simulation(VACUUM, backend="cpu")
    settle = sim.settle()
    sim.advance(0.01)
    run = vibrobed.read_run(out)
    last = run.snapshots[-1]
    now = sim.state()
    print(f"settled {settle:.4f} s (run.json {run.info['settle_time_s']:.4f} s); "
          f"t = {now['t']:.6f} s, last snapshot t = {last['t']:.6f} s, {len(run.snapshots)} "
          f"snapshots")
    assert settle == run.info["settle_time_s"]
    assert now["t"] == pytest.approx(last["t"], abs=1e-12)
    for k in ["x", "z", "vx", "vz", "angle", "omega", "radius", "species"]:
        diff = np.max(np.abs(now[k] - last[k]))
        assert np.array_equal(now[k], last[k]), f"{k} differs by up to {diff}"
    # and read independently of the package: the CSV as numpy reads it, centres in f32 hi + lo
    raw = np.genfromtxt(run.snapshots.files[-1], delimiter=",", skip_header=2, names=True,
                        dtype=None)
    f32 = lambda name: raw[name].astype(np.float32).astype(np.float64)
    assert np.array_equal(now["x"], f32("x") + f32("x_lo"))
    assert np.array_equal(now["z"], f32("z") + f32("z_lo"))
    assert np.array_equal(now["vz"], f32("vz"))
    series = sim.series()
    table = run.series
    cols = list(table.keys()) if isinstance(table, dict) else list(table.columns)
    assert list(series.keys() if isinstance(series, dict) else series.columns) == cols
    t_py, t_cli = np.asarray(series["t"]), np.asarray(table["t"])
    common = np.isin(np.round(t_cli, 9), np.round(t_py, 9))
    rows = int(common.sum())
    print(f"series: {len(t_py)} rows from Python, {len(t_cli)} in series.csv, {rows} shared")
    assert rows >= 10
    for c in ["segregation_index", "bed_height", "kinetic_energy", "base_force"]:
        a = np.asarray(series[c])[np.isin(np.round(t_py, 9), np.round(t_cli, 9))]
        b = np.asarray(table[c])[common]
        rel = np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-30))
        print(f"  {c}: largest relative difference {rel:.1e} (printed to 8 digits)")
        assert rel < 1e-6, c
    # Mixture A's bed is 800 glass and 200 bronze, inside the cell
    assert np.bincount(now["species"]).tolist() == [800, 200]
    assert np.all((now["x"] > 0) & (now["x"] < 0.025))
    assert np.all(now["z"] - now["radius"] > now["base_z"] - 1e-4)


def test_a_failing_bed_raises_runtime_error_naming_the_fault():
    """Springs a thousand times softer than the seed's: the bed sinks into itself while it
    settles, and the health check stops it as it stops `vibrobed run`."""
    s = vibrobed.Scenario.load(VACUUM)
    s.set("contact.particle.k_n", 0.2).set("contact.particle.k_t", 0.2)
    sim = vibrobed.Simulation(s, backend="cpu")
    with pytest.raises(RuntimeError) as e:
        sim.advance(0.01)
    print(f"RuntimeError: {e.value}")
    assert "health check failed while settling" in str(e.value)
    assert "overlap" in str(e.value)


def test_the_gas_grid_with_air_and_none_in_vacuum():
    sim = vibrobed.Simulation(AIR, backend="cpu")
    sim.advance(0.005)
    g = sim.gas()
    nz, nx = g["eps"].shape
    hx, hz = g["h"]
    print(f"gas: {nx} × {nz} cells of {hx * 1e3:.2f} × {hz * 1e3:.2f} mm; ε {g['eps'].min():.3f}"
          f"–{g['eps'].max():.3f}; p {g['p'].min():.1f}–{g['p'].max():.1f} Pa")
    assert abs(nx * hx - 0.025) < 1e-6 and abs(nz * hz - 0.05) < 1e-6
    assert np.all((g["eps"] > 0.2) & (g["eps"] <= 1.0))
    assert g["eps"][-1].min() > 0.99, "the top row is free of particles"
    assert g["eps"][0].mean() < 0.7, "the bottom row holds the bed"
    for k in ["p", "ux", "uz"]:
        assert g[k].shape == (nz, nx) and np.all(np.isfinite(g[k]))
    assert vibrobed.Simulation(VACUUM, backend="cpu").gas() is None


def test_the_gil_is_released_while_the_engine_steps():
    """Python runs while another thread advances the bed: the main thread, reading `sim.step`
    over and over during an advance of 10 000 steps (pieces of about 10⁶ particle-steps,
    after each of which the engine lets Python in), sees a step strictly between the advance's start and its end.
    Were the GIL held for the whole advance, Python could run only before or after it and would
    see only those two. An event, not a clock: the machine's speed and load do not enter."""
    sim = vibrobed.Simulation(VACUUM, backend="cpu", threads=1)
    sim.settle()
    start, k = sim.step, 10_000
    worker = threading.Thread(target=sim.advance, kwargs=dict(steps=k))
    seen = set()
    worker.start()
    while worker.is_alive():
        seen.add(sim.step)
    worker.join()
    between = sorted(s - start for s in seen if start < s < start + k)
    print(f"steps seen from Python during advance(steps={k}), from its start: {between}")
    assert sim.step == start + k
    assert between, "Python never ran during the advance: the GIL was held"


def test_advance_calls_from_two_threads_take_turns():
    """Two threads advance one bed at the same moment: each call runs whole, the second from
    where the first ended, so the bed steps 2k, one call returns k steps' time and the other
    2k steps', and the bed is the one a single thread's two calls give, byte for byte. Calls
    that interleaved their pieces would both aim at the same end and lose k steps."""
    k = 3000
    one = vibrobed.Simulation(VACUUM, backend="cpu", threads=1)
    one.settle()
    expected = [one.advance(steps=k), one.advance(steps=k)]
    two = vibrobed.Simulation(VACUUM, backend="cpu", threads=1)
    two.settle()
    start = two.step
    barrier = threading.Barrier(2)
    times = []

    def go():
        barrier.wait()
        times.append(two.advance(steps=k))

    threads = [threading.Thread(target=go) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    print(f"two threads' advance(steps={k}): returned {sorted(times)} s, one thread's "
          f"{expected} s; {two.step - start} steps")
    assert two.step - start == 2 * k, "a step was lost"
    assert sorted(times) == expected, "the calls did not take turns"
    a, b = one.state(), two.state()
    for key in ["x", "z", "vx", "vz", "angle", "omega"]:
        assert np.array_equal(a[key], b[key]), f"{key} differs from one thread's two calls"


SCRIPT = textwrap.dedent("""
    import os, signal, sys, threading, time
    import numpy as np
    import vibrobed
    path, n = sys.argv[1], int(sys.argv[2])
    # Python raises KeyboardInterrupt only where SIGINT was not ignored when it started, and a
    # shell's background job starts with it ignored: handled as at a terminal, wherever run
    signal.signal(signal.SIGINT, signal.default_int_handler)
    whole = vibrobed.Simulation(path, backend="cpu", threads=1)
    whole.settle()
    whole.advance(steps=n)
    sim = vibrobed.Simulation(path, backend="cpu", threads=1)
    sim.settle()
    start = sim.step
    sent = []
    def ctrl_c():
        # once the advance is under way (its step has moved on), however fast the machine
        while sim.step == start:
            time.sleep(0.001)
        sent.append((sim.step, time.perf_counter()))
        os.kill(os.getpid(), signal.SIGINT)
    threading.Thread(target=ctrl_c).start()
    try:
        sim.advance(steps=n)
        print("not interrupted")
    except KeyboardInterrupt:
        print(f"after {sim.step - sent[0][0]} {time.perf_counter() - sent[0][1]:.3f}")
    print(f"step {sim.step - start} of {n}")
    print(f"particles {sim.state()['x'].size}")
    sim.advance(steps=n - (sim.step - start))
    a, b = whole.state(), sim.state()
    same = all(np.array_equal(a[k], b[k]) for k in ["x", "z", "vx", "vz", "angle", "omega"])
    print(f"identical {same}")
""")


def test_ctrl_c_raises_keyboard_interrupt_and_the_bed_goes_on_bit_identical(scratch):
    """A SIGINT sent once an advance is under way raises KeyboardInterrupt within three pieces
    (the engine looks at Python's signals after each piece of about 10⁶ particle-steps; the
    sender reads the step and then signals, and a loaded machine may let a piece or two through
    between the two), and going on gives the bed of an uninterrupted advance."""
    script = scratch / "interrupt.py"
    script.write_text(SCRIPT)
    p = subprocess.run([sys.executable, str(script), str(VACUUM), "30000"],
                       capture_output=True, text=True, timeout=300)
    print(p.stdout, p.stderr[-2000:])
    assert p.returncode == 0
    lines = dict(l.split(" ", 1) for l in p.stdout.splitlines())
    assert "after" in lines, "advance was not interrupted"
    steps_after, seconds_after = lines["after"].split()
    # the engine's piece (base/stop.rs: piece): 10⁶ particle-steps, 1 to 4096 steps
    piece = min(max(1_000_000 // int(lines["particles"]), 1), 4096)
    print(f"KeyboardInterrupt {steps_after} steps ({seconds_after} s) after the signal; "
          f"a piece is {piece} steps")
    assert int(steps_after) <= 3 * piece, "Ctrl-C was not looked at between pieces"
    done, n = (int(x) for x in lines["step"].split(" of "))
    assert 0 < done < n, "stopped part way"
    assert lines["identical"] == "True", "going on after Ctrl-C changed the bed"


@needs_cli
def test_read_run_reads_series_snapshots_and_gas_lazily(scratch):
    out = scratch / "air"
    code, err = cli("run", AIR, "--duration", "0.004", "--backend", "cpu", "--quiet",
                    "--out", out)
    assert code == 0, err
    run = vibrobed.read_run(out)
    print(run)
    assert run.info["status"] == "finished"
    assert len(run.snapshots) == len(run.gas) > 0
    s = run.series
    assert "segregation_index" in (s.keys() if isinstance(s, dict) else s.columns)
    snap = run.snapshots[0]
    assert snap["x"].shape == (1000,) and snap["t"] == 0.0
    g = run.gas[-1]
    assert g["eps"].shape == (25, 13) and np.all(g["eps"] <= 1.0)
    assert run.scenario.vibration.frequency == 30.0
    with pytest.raises(ValueError, match="no such folder"):
        vibrobed.read_run(scratch / "nowhere")


@needs_cli
def test_analysis_returns_what_vibrobed_analyze_writes(scratch):
    out = scratch / "strobed"
    code, err = cli("run", VACUUM, "--duration", "0.1", "--backend", "cpu", "--quiet",
                    "--out", out)
    assert code == 0, err
    a = vibrobed.read_run(out).analysis()
    for key in ["segregation", "intensity_of_segregation", "profile", "convection",
                "surface", "flight"]:
        assert isinstance(a[key], dict), key
    assert "gas" not in a and "chambers" not in a
    import json
    assert a == json.loads((out / "analysis.json").read_text())
    code, err = cli("analyze", out)
    assert code == 0, err
    b = json.loads((out / "analysis.json").read_text())
    assert a == b, "the CLI and Python give the same analysis"
    print("rolls", a["convection"]["rolls"], "intensity", a["intensity_of_segregation"]["mean"])
    shutil.rmtree(out / "strobe")
    with pytest.raises(ValueError, match="strobe"):
        vibrobed.read_run(out).analysis()


@needs_cli
def test_analysis_after_a_resume_describes_the_lengthened_run(scratch):
    # analysis() analyses the run as it is now: an analysis.json of the shorter run is not
    # returned in its place (issue 45, item 7)
    out = scratch / "lengthened"
    code, err = cli("run", VACUUM, "--duration", "0.1", "--backend", "cpu", "--quiet",
                    "--checkpoint-every", "0.05", "--out", out)
    assert code == 0, err
    first = vibrobed.read_run(out).analysis()["analysed"]
    code, err = cli("resume", out, "--duration", "0.15", "--quiet")
    assert code == 0, err
    run = vibrobed.read_run(out)
    now = run.analysis()["analysed"]
    print("analysed before", first, "after", now)
    assert now["simulated_seconds"] == run.info["simulated_seconds"] > first["simulated_seconds"]
    assert now["steps"] == run.info["steps"]
    assert now["strobe_snapshots"] == run.info["strobes"]


@needs_cli
def test_read_run_refuses_what_is_not_whole(scratch):
    """read_run's readers take whole records or refuse by name: a run.json that is not JSON
    raises ValueError naming it (was a bare JSONDecodeError); snapshots come in the order of
    their steps (past snapshot 999 999 they came in name order, steps 782, 1173, 0, 391); a
    snapshot with a species beyond the run's raises naming the file and line; a series row
    that does not parse raises naming the file and line, and a torn last row is left out."""
    small = scratch / "small.toml"
    small.write_text(VACUUM.read_text().replace("count = 1000", "count = 100")
                     .replace("max_time = 0.5", "max_time = 0.002")
                     .replace("snapshot_interval = 1e-2", "snapshot_interval = 1e-3"))
    out = scratch / "run"
    code, err = cli("run", small, "--duration", "0.003", "--backend", "cpu", "--quiet",
                    "--out", out)
    assert code == 0, err
    snaps = out / "snapshots"
    for k, n in enumerate([999_998, 999_999, 1_000_000, 1_000_001]):
        (snaps / f"snapshot-{k:06}.csv").rename(snaps / f"snapshot-{n}.csv")
    run = vibrobed.read_run(out)
    steps = [s["step"] for s in run.snapshots]
    print(f"snapshot steps in order: {steps}")
    assert steps == [0, 391, 782, 1173]

    last = snaps / "snapshot-1000001.csv"
    lines = last.read_text().splitlines(keepends=True)
    fields = lines[10].split(",")
    fields[1] = "9"
    last.write_text("".join(lines[:10] + [",".join(fields)] + lines[11:]))
    with pytest.raises(ValueError, match=re.escape(f"{last}: line 11: particle 7 is of species 9")) as e:
        vibrobed.read_run(out).snapshots[3]
    print(f"species 9: {e.value}")

    series = out / "series.csv"
    text = series.read_text()
    whole = len(vibrobed.read_run(out).series["t"])
    series.write_text(text[:-8])
    torn = vibrobed.read_run(out).series["t"]
    print(f"torn last row: {len(torn)} rows of {whole}")
    assert len(torn) == whole - 1
    rows = text.splitlines(keepends=True)
    series.write_text("".join(rows[:2] + ["garbage" + rows[2]] + rows[3:]))
    with pytest.raises(ValueError, match=re.escape(f"{series} line 3: t = ") + ".* is not a number") as e:
        vibrobed.read_run(out).series
    print(f"garbage row: {e.value}")

    info = out / "run.json"
    info.write_text(info.read_text()[:100])
    with pytest.raises(ValueError, match=re.escape(f"{info}: not JSON")) as e:
        vibrobed.read_run(out)
    print(f"run.json cut short: {e.value}")


def test_tables_are_dataframes_with_pandas_and_dicts_of_arrays_without(monkeypatch):
    sim = vibrobed.Simulation(VACUUM, backend="cpu")
    sim.advance(0.003)
    pandas = pytest.importorskip("pandas", reason="pandas is not installed")
    frame = sim.series()
    print(f"with pandas: {type(frame).__name__} {frame.shape}, columns {list(frame.columns)[:5]}…")
    assert isinstance(frame, pandas.DataFrame) and len(frame) == 4
    monkeypatch.setitem(sys.modules, "pandas", None)   # as if pandas were not installed
    plain = sim.series()
    assert isinstance(plain, dict) and list(plain) == list(frame.columns)
    for k in plain:
        assert np.array_equal(plain[k], frame[k].to_numpy(), equal_nan=True), k


@needs_cli
def test_sweep_gives_the_table_vibrobed_sweep_writes(scratch):
    args = dict(frequency=[30.0], gamma="2:3:1", replicas=1, duration=0.05, backend="cpu")
    table = vibrobed.sweep(SCENARIOS / "mixture-c-200-45hz-g2.25.toml", out=scratch / "py",
                           **args)
    code, err = cli("sweep", SCENARIOS / "mixture-c-200-45hz-g2.25.toml", "--frequency",
                    "30:30:1", "--gamma", "2:3:1", "--duration", "0.05", "--backend", "cpu",
                    "--quiet", "--out", scratch / "cli")
    assert code == 0, err
    print({k: list(table[k]) for k in ["gamma", "mean_segregation", "state"]})
    assert list(table["gamma"]) == [2.0, 3.0]
    assert (scratch / "py" / "phase-diagram.png").exists()
    ours = (scratch / "py" / "sweep.csv").read_text()
    theirs = (scratch / "cli" / "sweep.csv").read_text()
    assert ours == theirs, "the same sweep, another table"
    # one set of column names: the table's are sweep.csv's, and a failed member's reason
    header = ours.splitlines()[0].split(",")
    print("columns:", list(table.keys()))
    assert list(table.keys()) == header + ["reason"]
    with pytest.raises(ValueError, match="--gamma|gamma"):
        vibrobed.sweep(VACUUM, frequency=30.0, gamma="3:2:1")


def test_species_fields_are_settable_by_index_and_a_table_round_trips():
    """`species.N.field` reads and sets one species' field; a list of tables (as get gives
    it) sets the whole list; a bad index raises ValueError naming the key."""
    s = vibrobed.Scenario.load(AIR)
    before = s.to_dict()
    s.set("species", s.get("species"))
    assert s.to_dict() == before, "set(get()) changed the scenario"
    s.set("species.1.density", 9000.0)
    print(f"species.1.density = {s.get('species.1.density')}, masses {s.check()['species_masses_kg']}")
    assert s.get("species.1.density") == 9000.0
    assert s.get("species")[1]["density"] == 9000.0
    assert s.get("species.0.density") == before["species"][0]["density"]
    species = s.get("species")
    species[0]["diameter"] = 4.5e-4
    s.set("species", species)
    assert s.get("species.0.diameter") == 4.5e-4
    with pytest.raises(ValueError, match=re.escape('species.5.density: "5" is not an index of a list of 2')):
        s.set("species.5.density", 1.0)
    with pytest.raises(ValueError, match=re.escape("species[0].density = -1: must be positive")):
        s.set("species.0.density", -1.0)
    assert s.get("species.0.diameter") == 4.5e-4, "a refused change leaves the scenario as it was"


def test_simulation_threads_give_the_same_bed():
    """Simulation(threads=N) runs on N CPU threads (its device says so) and gives the same
    bytes for 1 and 2; threads below 1 raise ValueError naming the argument."""
    small = vibrobed.Scenario.load(AIR).set("settle.max_time", 0.01)
    beds = []
    for n in (1, 2):
        sim = vibrobed.Simulation(small, backend="cpu", threads=n)
        sim.advance(0.002)
        print(f"threads={n}: {sim.threads} threads, device {sim.device[1]!r}")
        assert sim.threads == n
        assert sim.device[1] == f"CPU, {n} thread" + ("s" if n > 1 else "")
        beds.append(sim.state())
    for k in ("x", "z", "vx", "vz", "omega"):
        assert np.array_equal(beds[0][k], beds[1][k]), f"{k} differs on 1 and 2 threads"
    for bad in (0, -1):
        with pytest.raises(ValueError, match=f"threads = {bad}: give a whole number from 1"):
            vibrobed.Simulation(small, backend="cpu", threads=bad)


def test_sweep_arguments_and_out_follow_the_clis_rules(scratch):
    """replicas and threads below 1 raise ValueError naming them (were OverflowError); an
    `out` holding the same sweep goes on from its sweep.csv, one holding another sweep is
    refused unless overwrite=True, as `vibrobed sweep --out` does."""
    small = vibrobed.Scenario.load(SCENARIOS / "mixture-c-200-45hz-g2.25.toml")
    small.set("settle.max_time", 0.01)
    args = dict(frequency=[30.0], duration=0.004, backend="cpu")
    for name, bad in [("replicas", -1), ("replicas", 0), ("threads", -1), ("threads", 0)]:
        with pytest.raises(ValueError, match=f"{name} = {bad}: give a whole number from 1") as e:
            vibrobed.sweep(small, gamma=[2.0], **{name: bad}, **args)
        print(f"{name}={bad}: {e.value}")
    out = scratch / "sweep"
    first = vibrobed.sweep(small, gamma=[2.0], out=out, **args)
    csv = (out / "sweep.csv").read_text()
    again = vibrobed.sweep(small, gamma=[2.0], out=out, **args)
    # the members come back from sweep.csv, as the CLI's do when it goes on
    assert list(again["mean_segregation"]) == pytest.approx(list(first["mean_segregation"]), abs=1e-8)
    assert (out / "sweep.csv").read_text() == csv
    with pytest.raises(ValueError, match="holds another sweep.*overwrite=True") as e:
        vibrobed.sweep(small, gamma=[3.0], out=out, **args)
    print(f"another sweep: {e.value}")
    assert (out / "sweep.csv").read_text() == csv, "a refused sweep left the folder as it was"
    other = vibrobed.sweep(small, gamma=[3.0], out=out, overwrite=True, **args)
    assert list(other["gamma"]) == [3.0]
    code, err = cli("sweep", SCENARIOS / "mixture-c-200-45hz-g2.25.toml", "--frequency",
                    "30:30:1", "--gamma", "2:2:1", "--duration", "0.004", "--backend", "cpu",
                    "--quiet", "--out", out)
    print(f"the CLI on the same folder: exit {code}: {err.strip()}")
    assert code != 0 and "holds another sweep" in err


def test_a_first_simulation_without_a_runtime_dir_prints_no_error_line():
    """With no XDG_RUNTIME_DIR (a headless machine, a container), importing the package and
    looking for a GPU prints no `error:` line (the Vulkan loader's `XDG_RUNTIME_DIR is invalid
    or not set` was printed on every successful run)."""
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    code = textwrap.dedent(f"""
        import vibrobed
        s = vibrobed.Scenario.load({str(VACUUM)!r}).set("settle.max_time", 0.002)
        sim = vibrobed.Simulation(s, backend="auto")
        sim.advance(steps=10)
        print(sim.device)
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    print(f"exit {p.returncode}; stdout {p.stdout.strip()!r}; stderr {p.stderr.strip()!r}")
    assert p.returncode == 0, p.stderr
    assert "error" not in p.stderr.lower(), p.stderr


def test_advance_and_sweep_draw_a_progress_bar_only_where_asked(capsys):
    """`progress=True` draws a bar of the steps (or of the members' shaking) on sys.stderr,
    ending at 100 % and a new line; the default draws none where sys.stderr is no terminal
    (here pytest's capture), nor does False; the steps shaken are the same either way."""
    small = vibrobed.Scenario.load(VACUUM).set("settle.max_time", 0.01)
    sim = vibrobed.Simulation(small, backend="cpu", threads=1)
    sim.settle()
    capsys.readouterr()
    sim.advance(steps=3000, progress=True)
    err = capsys.readouterr().err
    with capsys.disabled():
        print(f"bar: {err.strip().split(chr(13))[-1]!r}")
    assert "100.0 % of 3000 steps" in err and err.endswith("\n"), err
    assert err.count("\r") >= 2, "drawn at the start and at the end"
    for progress in (None, False):
        sim.advance(steps=1000, progress=progress)
        assert capsys.readouterr().err == "", f"progress={progress} drew on a captured stderr"
    assert sim.step == 5000
    table = vibrobed.sweep(small, frequency=30.0, gamma="2:3:1", duration=0.01, threads=1,
                           progress=True)
    err = capsys.readouterr().err
    with capsys.disabled():
        print(f"sweep's bar: {err.strip().split(chr(13))[-1]!r}")
    assert re.search(r"100\.0 % of \d+ member-steps", err), err
    assert len(table["gamma"]) == 2
    vibrobed.sweep(small, frequency=30.0, gamma=2.0, duration=0.01, threads=1)
    assert capsys.readouterr().err == ""
