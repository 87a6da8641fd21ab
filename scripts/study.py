#!/usr/bin/env python3
"""The studies of docs/studies/: each "differs" of docs/results.md set against the parameter
that may explain it, from real runs.

    python3 scripts/study.py c200-width --runs STUDY_RUNS --runs CASE_RUNS --out docs/studies

Each study names its run folders (docs/studies/NAME.md says how each was made: the shipped
scenario with one field changed, `vibrobed run ... --backend cpu --threads 1`); every folder is
analysed with `vibrobed analyze` (--vibrobed, default target/release/vibrobed), its figures read
from analysis.json (and for the windows of c600-9hz-20s from its strobe snapshots), and the study
writes NAME.csv (one row a run) and NAME.svg (mean ± standard error over the seeds at each
value of the parameter, with air and in vacuum). A folder that is missing is named and left
out; nothing is dropped for its result. Standard library only.
"""

import argparse
import csv
import json
import math
import os
import subprocess
import sys

SEEDS = range(1, 11)


def find(roots, name):
    """The folder `name` under the first of `roots` that holds it, else None."""
    for r in roots:
        p = os.path.join(r, name)
        if os.path.isfile(os.path.join(p, "run.json")):
            return p
    return None


def analysed(vibrobed, folder):
    """The folder's analysis (analysed anew: `vibrobed analyze` is quick and keeps it current)."""
    r = subprocess.run([vibrobed, "analyze", folder], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"vibrobed analyze {folder} failed:\n{r.stderr}")
    with open(os.path.join(folder, "analysis.json")) as f:
        return json.load(f)


def run_json(folder):
    with open(os.path.join(folder, "run.json")) as f:
        return json.load(f)


def done(rj):
    """Whether a run is to be read: finished, or stopped by the health check while it shook
    (read up to the stop, as the report does)."""
    reason = rj.get("reason") or ""
    return rj.get("status") == "finished" or (
        rj.get("status") == "failed" and reason.startswith("health check failed at t = "))


def pointer(a, path):
    for k in path.strip("/").split("/"):
        if not isinstance(a, dict) or k not in a:
            return None
        a = a[k]
    return a if isinstance(a, (int, float)) else None


def mean_se(v):
    v = [x for x in v if x is not None and math.isfinite(x)]
    if not v:
        return None, None, 0
    m = sum(v) / len(v)
    if len(v) < 2:
        return m, None, 1
    s = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))
    return m, s / math.sqrt(len(v)), len(v)


def strobe_frames(folder):
    """(t, [(z above the base, species)]) of each strobe snapshot, in step order."""
    d = os.path.join(folder, "strobe")
    out = []
    for name in sorted(os.listdir(d)):
        if not (name.startswith("strobe-") and name.endswith(".csv")):
            continue
        t = base = None
        grains = []
        with open(os.path.join(d, name)) as f:
            for line in f:
                if line.startswith("# t="):
                    fields = dict(kv.split("=") for kv in line[2:].split())
                    t, base = float(fields["t"]), float(fields["base_z"])
                elif line[0].isdigit():
                    c = line.split(",")
                    grains.append((float(c[3]) - base, int(c[1])))
        out.append((t, grains))
    return out


def sandwich_by_window(folder, heavy, width_s):
    """The heavy number fraction of the top and bottom quarter (by height) less the middle
    half's, the smaller of the two (the report's "top and bottom" figure), over each window
    of `width_s` s of strobe snapshots: [(window start, figure, top − middle, bottom −
    middle)]."""
    rows = {}
    for t, grains in strobe_frames(folder):
        g = sorted(grains)
        q = len(g) // 4
        frac = lambda s: sum(1 for x in s if x[1] == heavy) / len(s)
        b, m, top = frac(g[:q]), frac(g[q:len(g) - q]), frac(g[len(g) - q:])
        rows.setdefault(int(t // width_s), []).append((min(top - m, b - m), top - m, b - m))
    mean = lambda v, i: sum(x[i] for x in v) / len(v)
    return [(k * width_s, mean(v, 0), mean(v, 1), mean(v, 2)) for k, v in sorted(rows.items())]


def svg(path, title, xlabel, ylabel, series, log_x=False, hline=None):
    """A plot of `series` {label: [(x, mean, se or None)]}: points joined by lines, error bars
    of one standard error, a dashed line at `hline` (a threshold)."""
    W, H, L, R, T, B = 640, 420, 80, 170, 40, 60
    pts = [(x, m, e or 0.0) for s in series.values() for (x, m, e) in s if m is not None]
    if not pts:
        return
    fx = (lambda x: math.log10(x)) if log_x else (lambda x: x)
    xs = [fx(p[0]) for p in pts]
    ys = [p[1] - p[2] for p in pts] + [p[1] + p[2] for p in pts] + ([hline] if hline is not None else [])
    x0, x1 = min(xs), max(xs)
    y0, y1 = min(ys), max(ys)
    pad = 0.08 * ((x1 - x0) or 1.0)
    x0, x1 = x0 - pad, x1 + pad
    pad = 0.1 * ((y1 - y0) or 1.0)
    y0, y1 = y0 - pad, y1 + pad
    X = lambda x: L + (fx(x) - x0) / (x1 - x0) * (W - L - R)
    Y = lambda y: H - B - (y - y0) / (y1 - y0) * (H - T - B)
    colours = ["#1f5fbf", "#c0392b", "#27864a", "#8e44ad", "#d35400"]
    o = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="13">',
         f'<rect width="{W}" height="{H}" fill="white"/>',
         f'<text x="{W / 2}" y="22" text-anchor="middle" font-size="15">{title}</text>',
         f'<line x1="{L}" y1="{H - B}" x2="{W - R}" y2="{H - B}" stroke="black"/>',
         f'<line x1="{L}" y1="{T}" x2="{L}" y2="{H - B}" stroke="black"/>',
         f'<text x="{(L + W - R) / 2}" y="{H - 18}" text-anchor="middle">{xlabel}</text>',
         f'<text x="18" y="{(T + H - B) / 2}" text-anchor="middle" transform="rotate(-90 18 {(T + H - B) / 2})">{ylabel}</text>']
    for k in range(6):
        y = y0 + (y1 - y0) * k / 5
        o.append(f'<line x1="{L - 4}" y1="{Y(y):.1f}" x2="{L}" y2="{Y(y):.1f}" stroke="black"/>')
        o.append(f'<text x="{L - 7}" y="{Y(y) + 4:.1f}" text-anchor="end">{y:.3g}</text>')
    for x in sorted({p[0] for p in pts}):
        o.append(f'<line x1="{X(x):.1f}" y1="{H - B}" x2="{X(x):.1f}" y2="{H - B + 4}" stroke="black"/>')
        o.append(f'<text x="{X(x):.1f}" y="{H - B + 18}" text-anchor="middle">{x:g}</text>')
    if hline is not None and y0 < hline < y1:
        o.append(f'<line x1="{L}" y1="{Y(hline):.1f}" x2="{W - R}" y2="{Y(hline):.1f}" stroke="grey" stroke-dasharray="5,4"/>')
        o.append(f'<text x="{W - R + 4}" y="{Y(hline) + 4:.1f}" fill="grey">threshold</text>')
    if y0 < 0 < y1:
        o.append(f'<line x1="{L}" y1="{Y(0):.1f}" x2="{W - R}" y2="{Y(0):.1f}" stroke="#bbb"/>')
    for n, (label, s) in enumerate(series.items()):
        c = colours[n % len(colours)]
        s = [p for p in s if p[1] is not None]
        if len(s) > 1:
            d = " ".join(f"{X(x):.1f},{Y(m):.1f}" for x, m, _ in s)
            o.append(f'<polyline points="{d}" fill="none" stroke="{c}" stroke-width="2"/>')
        for x, m, e in s:
            if e:
                o.append(f'<line x1="{X(x):.1f}" y1="{Y(m - e):.1f}" x2="{X(x):.1f}" y2="{Y(m + e):.1f}" stroke="{c}"/>')
            o.append(f'<circle cx="{X(x):.1f}" cy="{Y(m):.1f}" r="4" fill="{c}"/>')
        o.append(f'<rect x="{W - R + 12}" y="{T + 20 * n}" width="12" height="12" fill="{c}"/>')
        o.append(f'<text x="{W - R + 30}" y="{T + 20 * n + 11}">{label}</text>')
    o.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(o) + "\n")


def case_run(case, vacuum, k):
    """The report's name for seed k of `case` (its `-vacuum` twin): `<case>`, `<case>.seedK`."""
    return case + ("-vacuum" if vacuum else "") + ("" if k == 1 else f".seed{k}")


def numbered(cases, vacuum_too=True):
    """A study over a list of cases: its values 1..n (the plot's x) and the folder of each
    (value, side, seed): the report's run of case n, its vacuum twin unless not `vacuum_too`."""
    def folder(v, vacuum, k):
        return None if vacuum and not vacuum_too else case_run(cases[v - 1], vacuum, k)

    return list(range(1, len(cases) + 1)), folder


def found(args, values, folder_of, missing):
    """Each run to read, for each value of the parameter, side (air, vacuum) and seed:
    (value, vacuum, seed, name, folder, run.json). `folder_of(value, vacuum, seed)` names its
    folder (None: no such run). A run not found among the first --seeds, or not finished, is
    named in `missing`."""
    for v in values:
        for vacuum in (False, True):
            for k in SEEDS:
                name = folder_of(v, vacuum, k)
                if name is None:
                    continue
                folder = find(args.runs, name)
                if folder is None:
                    if k <= args.seeds:
                        missing.append(name)
                    continue
                rj = run_json(folder)
                if not done(rj):
                    missing.append(f"{name} (status {rj.get('status')}: not finished)")
                    continue
                yield v, vacuum, k, name, folder, rj


def row_of(value, vacuum, k, name, rj, **figures):
    """One row of a study's table."""
    return {"value": value, "air": "vacuum" if vacuum else "air", "seed": k, "run": name,
            "status": rj.get("status"), "simulated_s": rj.get("simulated_seconds"), **figures}


def per_value(args, values, folder_of, figures):
    """One row a run ([`found`]) with its figures, `figures` {column: function of (analysis,
    folder)}. Returns the rows and the runs not read."""
    rows, missing = [], []
    for v, vacuum, k, name, folder, rj in found(args, values, folder_of, missing):
        a = analysed(args.vibrobed, folder)
        rows.append(row_of(v, vacuum, k, name, rj, **{c: f(a, folder) for c, f in figures.items()}))
    return rows, missing


def summary(rows, col, values):
    """{side: [(value, mean, se)]} of column `col` over the seeds."""
    out = {}
    for side in ("air", "vacuum"):
        pts = []
        for v in values:
            m, e, n = mean_se([r[col] for r in rows if r["value"] == v and r["air"] == side])
            if n:
                pts.append((v, m, e))
        if pts:
            out[f"with air" if side == "air" else "in vacuum"] = pts
    return out


def write_csv(path, rows):
    if not rows:
        return
    cols = list(rows[0].keys())
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def print_table(rows, cols, values):
    print("| value | side | seeds | " + " | ".join(cols) + " |")
    print("|---|---|---|" + "---|" * len(cols))
    for v in values:
        for side in ("air", "vacuum"):
            sel = [r for r in rows if r["value"] == v and r["air"] == side]
            if not sel:
                continue
            cells = []
            for c in cols:
                m, e, n = mean_se([r[c] for r in sel])
                cells.append("—" if m is None else (f"{m:+.3f}" if e is None else f"{m:+.3f} ± {e:.3f}"))
            stopped = sum(1 for r in sel if r["status"] != "finished")
            seeds = f"{len(sel)}" + (f" ({stopped} stopped)" if stopped else "")
            print(f"| {v:g} | {side} | {seeds} | " + " | ".join(cells) + " |")


DELTA = lambda a, _: pointer(a, "/segregation/mean_second_half")


def c200_width(args):
    widths = [0.00625, 0.0125, 0.025, 0.05]
    def folder(w, vacuum, k):
        if w == 0.025:
            return case_run("mixture-c-200-45hz-g2.25", vacuum, k)
        return f"c200-w{w}" + ("-vacuum" if vacuum else "") + f".seed{k}"

    rows, missing = per_value(args, widths, folder, {"delta": DELTA})
    return rows, missing, widths, ["delta"], dict(
        title="Mixture C of 200 at 45 Hz, Γ 2.25: Δ̄ against the box width",
        xlabel="box width, m (200 particles: narrower is deeper)", ylabel="Δ̄ over the second half (+: bronze on top)",
        col="delta", log_x=True, hline=0.05)


def t600_kn(args):
    kns = [125.0, 250.0, 500.0]
    def folder(kn, vacuum, k):
        if kn == 250.0:
            return case_run("table2-600-7.0hz-g2.0", vacuum, k)
        return f"t600-kn{kn}" + ("-vacuum" if vacuum else "") + f".seed{k}"

    figs = {"void": lambda a, _: pointer(a, "/flight/void_layers/frames_with_void"),
            "heavy_lifted": lambda a, _: pointer(a, "/flight/void_layers/frames_with_heavy_lifted"),
            "delta": DELTA,
            "flight_cycles": lambda a, _: pointer(a, "/flight/duration_mean_cycles")}
    rows, missing = per_value(args, kns, folder, figs)
    return rows, missing, kns, list(figs), dict(
        title="Table 2 of 600 at 7 Hz, Γ 2: void layers against the stiffness",
        xlabel="k_n = k_t, N/m", ylabel="share of snapshots with a void layer in the bed",
        col="void", log_x=True, hline=0.1)


def c600_9hz(args):
    windows = [0.0, 4.0, 8.0, 12.0, 16.0]

    def folder(_, vacuum, k):
        return "c600-9hz-20s" + ("-vacuum" if vacuum else "") + f".seed{k}"

    rows, missing = [], []
    for _, vacuum, k, name, f, rj in found(args, [None], folder, missing):
        species = rj["scenario"]["species"]
        heavy = max(range(len(species)), key=lambda s: species[s]["density"])
        for start, fig, top, bottom in sandwich_by_window(f, heavy, 4.0):
            rows.append(row_of(start, vacuum, k, name, rj, sandwich=fig,
                               top_less_middle=top, bottom_less_middle=bottom))
    return rows, missing, windows, ["sandwich", "top_less_middle", "bottom_less_middle"], dict(
        title="Mixture C of 600 at 9 Hz, Γ 2 over 20 s: top and bottom, window by window",
        xlabel="start of the 4 s window, s", ylabel="min(top − middle, bottom − middle) heavy fraction",
        col="sandwich", log_x=False, hline=0.1)


def partition(args):
    # 0: the shipped cell (gap 1.2 mm, divider to 35 mm); gaps of 2.5 and 5 mm; a divider to 10 mm
    geometries = [1.2, 2.5, 5.0, 10.0]
    def folder(g, vacuum, k):
        if vacuum:
            return None
        if g == 1.2:
            return case_run("partition-cell-45hz-g2.25", False, k)
        if g == 10.0:
            return f"part-top0.010.seed{k}"
        return f"part-gap{g / 1000:g}.seed{k}"

    def gap(a, _):
        best = None
        for c in (a.get("chambers") or {}).get("per_chamber") or []:
            v = [x for x in (c.get("final") or {}).values() if isinstance(x, (int, float))]
            if len(v) >= 2:
                best = max(best or 0.0, max(v) - min(v))
        return best

    figs = {"chamber_gap": gap,
            "separation_time_s": lambda a, _: pointer(a, "/chambers/separation_time_s")}
    rows, missing = per_value(args, geometries, folder, figs)
    return rows, missing, geometries, list(figs), dict(
        title="Partition cell at 45 Hz, Γ 2.25: the chambers' separation against the geometry",
        xlabel="gap under the divider, mm (10: the shipped gap, the divider's top at 10 mm)",
        ylabel="largest gap between the species' final shares", col="chamber_gap", log_x=False, hline=0.2)


def tilt_held(args):
    # the seed's pictures of Table 2 of 1000 at 7 Hz, Γ 2 show the tilt at 10, 13, 17 and 19 s
    times = [10.0, 13.0, 17.0, 19.0]

    def folder(t, vacuum, k):
        return case_run("table2-1000-7.0hz-g2.0", vacuum, k)

    rows, missing = [], []
    for _, vacuum, k, name, f, rj in found(args, [None], folder, missing):
        a = analysed(args.vibrobed, f)
        ts, tilt = a["surface"]["t_s"], a["surface"]["tilt_deg"]
        way = 1.0 if sum(tilt) >= 0 else -1.0  # the way the run's mean tilt leans
        out_of_noise = [x for x in tilt if abs(x) > 2.0]
        late = [x for t, x in zip(ts, tilt) if t >= 10.0]
        share = lambda v: max(sum(x > 0 for x in v), sum(x < 0 for x in v)) / len(v) if v else None
        windows = []
        for t in times:
            w = [x for u, x in zip(ts, tilt) if t - 1.0 <= u <= t]
            windows.append(sum(w) / len(w) if w else None)
        held = int(all(m is not None and abs(m) > 2.0 for m in windows)
                   and len({m > 0 for m in windows}) == 1)
        for t, m in zip(times, windows):
            rows.append(row_of(t, vacuum, k, name, rj,
                               tilt_the_runs_way=None if m is None else m * way,
                               held_at_the_four=held,
                               persistence=a["surface"]["tilt_persistence"],
                               persistence_beyond_2deg=share(out_of_noise),
                               persistence_from_10s=share(late),
                               flips_per_s=a["surface"]["tilt_flips_per_s"]))
    return rows, missing, times, ["tilt_the_runs_way", "held_at_the_four", "persistence",
                                  "persistence_beyond_2deg", "persistence_from_10s",
                                  "flips_per_s"], dict(
        title="Table 2 of 1000 at 7 Hz, Γ 2: the tilt at the seed's four times",
        xlabel="end of the 1 s window, s (the seed's pictures: 10, 13, 17, 19 s)",
        ylabel="window's mean tilt the way the run leans, °", col="tilt_the_runs_way",
        log_x=False, hline=2.0)


def strobe_grains(folder, after_s):
    """(t, {id: (species, x, z above the base)}) of each strobe snapshot from `after_s` s on."""
    d = os.path.join(folder, "strobe")
    out = []
    for name in sorted(os.listdir(d)):
        if not (name.startswith("strobe-") and name.endswith(".csv")):
            continue
        with open(os.path.join(d, name)) as f:
            head = f.readline() and f.readline()
            fields = dict(kv.split("=") for kv in head[2:].split())
            t, base = float(fields["t"]), float(fields["base_z"])
            if t < after_s:
                continue
            grains = {}
            for line in f:
                if line[0].isdigit():
                    c = line.split(",", 4)
                    grains[int(c[0])] = (int(c[1]), float(c[2]), float(c[3]) - base)
        out.append((t, grains))
    return out


def tracer_species(rj):
    """The index of the tracer's species in the run's scenario."""
    names = [sp["name"] for sp in rj["scenario"]["species"]]
    return names.index(rj["scenario"]["tracer"]["species"])


def analysed_frames(a, folder):
    """The strobe snapshots of `folder` that its analysis `a` reads (the start-up left out, one
    a period of the bed's motion: the times of `surface.t_s`), as [`strobe_grains`] gives them."""
    used = {round(t, 6) for t in a["surface"]["t_s"]}
    return [(t, g) for t, g in strobe_grains(folder, 0.0) if round(t, 6) in used]


TRACER_CASES = ["mixture-a", "mixture-a-40hz-g4.0", "table2-1000-6.3hz-g1.6", "table2-1000-7.0hz-g2.0"]


def tracer_path(args):
    # each case's runs: the tracer (particle 0, of the dense species) and the bed's drift by
    # the side walls, from the strobe snapshots from 1 s on (the start-up left out)
    values, folder = numbered(TRACER_CASES)

    rows, missing = [], []
    for v, vacuum, k, name, f, rj in found(args, values, folder, missing):
        a = analysed(args.vibrobed, f)
        band, width = a["tracer"]["near_wall_m"], rj["scenario"]["container"]["width"]
        at_wall = lambda x: x < band or x > width - band
        every = strobe_grains(f, 0.0)
        frames = [(t, g) for t, g in every if t >= 1.0]
        near = rank = 0
        up_at_wall = up = 0.0
        drift = {True: [0.0, 0], False: [0.0, 0]}
        for (t0, g0), (t1, g1) in zip(frames, frames[1:]):
            dt = t1 - t0
            for i, (_, x, z) in g0.items():
                if i in g1:
                    d = drift[at_wall(x)]
                    d[0] += (g1[i][2] - z) / dt
                    d[1] += 1
            _, x0, z0 = g0[0]
            rise = g1[0][2] - z0
            if rise > 0:
                up += rise
                up_at_wall += rise if at_wall(x0) else 0.0
        first = next((t for t, g in every if at_wall(g[0][1])), None)
        dense = tracer_species(rj)
        dense_near = dense_all = 0
        for _, g in frames:
            _, x, z = g[0]
            near += at_wall(x)
            for (sp, xx, _) in g.values():
                if sp == dense:
                    dense_all += 1
                    dense_near += at_wall(xx)
            rank += sum(1 for (_, _, zz) in g.values() if zz < z) / (len(g) - 1)
        n = len(frames)
        rows.append(row_of(v, vacuum, k, name, rj,
                           near_walls=a["tracer"]["near_walls"], baseline=a["tracer"]["baseline"],
                           near_walls_from_1s=near / n, dense_near_walls=dense_near / dense_all,
                           height_rank=rank / n, reached_a_wall=int(first is not None),
                           first_at_a_wall_s=first,
                           rise_at_walls=up_at_wall / up if up > 0 else None,
                           wall_drift_mm_s=1e3 * drift[True][0] / drift[True][1],
                           interior_drift_mm_s=1e3 * drift[False][0] / drift[False][1]))
    return rows, missing, values, ["near_walls", "baseline", "near_walls_from_1s", "dense_near_walls", "height_rank",
                                   "reached_a_wall", "first_at_a_wall_s",
                                   "rise_at_walls", "wall_drift_mm_s", "interior_drift_mm_s"], dict(
        title="The tracer by the side walls, and the bed's drift there",
        xlabel="1 Mixture A 30 Hz · 2 Mixture A 40 Hz · 3 Table 2 (1000) 6.3 Hz · 4 the same, 7 Hz",
        ylabel="share of snapshots with the tracer within 5 d of a wall", col="near_walls",
        log_x=False, hline=0.5)


def danckwerts(cells, minimum):
    """Danckwerts' intensity of {cell: (particles, heavy)} over the cells with at least
    `minimum` particles (None where none counts or one species only)."""
    used = [(n, h / n) for n, h in cells.values() if n >= minimum]
    total = sum(n for n, _ in used)
    if total == 0:
        return None
    cbar = sum(n * c for n, c in used) / total
    var = sum(n * (c - cbar) ** 2 for n, c in used) / total
    norm = cbar * (1 - cbar)
    return var / norm if norm > 0 else None


def concentrates_excess(frames, heavy, cell, draws, rng):
    """The excess of docs/analysis.md's `local_concentrates` (Danckwerts' intensity of the
    time-mean heavy field over square cells of `cell` m, less its mean over `draws`
    relabellings of the species within height strata, particle by particle) of `frames`
    [{id: (species, x, z)}], as core/src/measure/analysis/concentrates.rs forms it."""
    ids = sorted(frames[0])
    minimum = 3.0 * len(frames)
    visits = {k: {} for k in ids}
    for g in frames:
        for k in ids:
            _, x, z = g[k]
            c = (math.floor(x / cell), math.floor(z / cell))
            visits[k][c] = visits[k].get(c, 0) + 1

    def field(labels):
        cells = {}
        for k in ids:
            for c, n in visits[k].items():
                e = cells.setdefault(c, [0, 0])
                e[0] += n
                e[1] += n * labels[k]
        return {c: tuple(v) for c, v in cells.items()}

    species = {k: int(frames[0][k][0] == heavy) for k in ids}
    i = danckwerts(field(species), minimum)
    if i is None:
        return None
    strata = {}
    for k in ids:
        z = sum(g[k][2] for g in frames) / len(frames)
        strata.setdefault(math.floor(z / cell), []).append(k)
    base = []
    for _ in range(draws):
        new = {}
        for members in strata.values():
            labels = [species[k] for k in members]
            rng.shuffle(labels)
            new.update(zip(members, labels))
        b = danckwerts(field(new), minimum)
        if b is not None:
            base.append(b)
    return i - sum(base) / len(base) if base else None


CONCENTRATE_CASES = ["mixture-a", "mixture-a-40hz-g4.0", "mixture-b-30hz-g3.0", "mixture-a-20hz-g2.0"]
CONCENTRATE_WINDOWS_S = [0.5, 2.0]


def concentrates_scale(args):
    # Mixture A at 30 Hz, Γ 3.5 and 40 Hz, Γ 4, Mixture B at 30 Hz, Γ 3 (the seed: local
    # concentrates) and the control Mixture A at 20 Hz, Γ 2 (the seed: nothing happens): the
    # excess over the report's whole run at cells of 2, 3 (the report's) and 5 d, and at 3 d
    # over windows of 0.5 and 2 s of the second half (the seed's Figure 7 has six pictures in
    # about 10 s, one each 1.7 s) and in single snapshots (every fifth of the second half),
    # from the snapshots the analysis reads
    import random

    values, folder = numbered(CONCENTRATE_CASES)

    rows, missing = [], []
    for v, vacuum, k, name, f, rj in found(args, values, folder, missing):
        a = analysed(args.vibrobed, f)
        frames = analysed_frames(a, f)
        species = rj["scenario"]["species"]
        heavy = max(range(len(species)), key=lambda i: species[i]["density"])
        d = sum(sp["diameter"] * sp["fraction"] for sp in species) / sum(sp["fraction"] for sp in species)
        rng = random.Random(k)
        whole = [g for _, g in frames]
        figs = {f"excess_{c:g}d": concentrates_excess(whole, heavy, c * d, 20, rng) for c in (2, 3, 5)}
        half = frames[-1][0] / 2
        for w in CONCENTRATE_WINDOWS_S:
            wins = {}
            for t, g in frames:
                if t >= half:
                    wins.setdefault(int((t - half) // w), []).append(g)
            ex = [concentrates_excess(g, heavy, 3 * d, 20, rng) for g in wins.values() if len(g) >= 3]
            ex = [e for e in ex if e is not None]
            figs[f"excess_3d_{w:g}s"] = sum(ex) / len(ex) if ex else None
        one = [concentrates_excess([g], heavy, 3 * d, 20, rng)
               for t, g in frames[::5] if t >= half]
        one = [e for e in one if e is not None]
        figs["excess_3d_snapshot"] = sum(one) / len(one) if one else None
        rows.append(row_of(v, vacuum, k, name, rj, report_excess=a["local_concentrates"]["excess"],
                           **figs, lifetime_cycles=a["local_concentrates"]["lifetime_cycles"]))
    cols = ["report_excess", "excess_2d", "excess_3d", "excess_5d"] + [
        f"excess_3d_{w:g}s" for w in CONCENTRATE_WINDOWS_S] + ["excess_3d_snapshot", "lifetime_cycles"]
    return rows, missing, values, cols, dict(
        title="Local concentrates in single snapshots (cells of 3 d), the most they show",
        xlabel="1 Mixture A 30 Hz · 2 Mixture A 40 Hz · 3 Mixture B 30 Hz · 4 Mixture A 20 Hz (control)",
        ylabel="excess, single snapshots of the second half", col="excess_3d_snapshot",
        log_x=False, hline=0.05)


def touching(grains, radius):
    """Which of `grains` {id: (species, x, z)} touch another (centres within 1.2 times the
    sum of their radii, as core/src/measure/analysis/surface.rs's `touching`): the others are in
    flight above the bed, the splash layer. `radius` {id: m}."""
    reach = 2.4 * max(radius.values())
    grid = {}
    for k, (_, x, z) in grains.items():
        grid.setdefault((math.floor(x / reach), math.floor(z / reach)), []).append(k)
    out = {}
    for k, (_, x, z) in grains.items():
        i, j = math.floor(x / reach), math.floor(z / reach)
        out[k] = any(
            o != k and (grains[o][1] - x) ** 2 + (grains[o][2] - z) ** 2
            < (1.2 * (radius[o] + radius[k])) ** 2
            for di in (-1, 0, 1) for dj in (-1, 0, 1) for o in grid.get((i + di, j + dj), ()))
    return out


def rolls_by_depth(frames, radius, width, cell):
    """The roll finder of core/src/measure/analysis/convection.rs (each column's vertical drift over
    consecutive `frames` less the bed's, each cycle one sample; bands beyond 2 standard errors
    and 0.15 of the largest; a roll at each boundary of an up and a down band) over the whole
    depth, over the particles above the median height of each pair's first frame (the upper
    half) and over those below: {part: (rolls, walls)}."""
    nx = max(1, round(width / cell))
    cx = width / nx
    parts = ("whole", "upper", "lower")
    cycles = {p: [] for p in parts}
    flying = [touching(g, radius) for _, g in frames]
    for (p0, (t0, g0)), (t1, g1) in zip(enumerate(frames), frames[1:]):
        dt = t1 - t0
        if dt <= 0:
            continue
        median = sorted(z for _, _, z in g0.values())[len(g0) // 2]
        sums = {p: ([0.0] * nx, [0] * nx) for p in parts}
        for k, (_, x, z) in g0.items():
            if k not in g1 or not (flying[p0][k] and flying[p0 + 1][k]):
                continue
            _, x1, z1 = g1[k]
            i = min(nx - 1, max(0, math.floor(0.5 * (x + x1) / cx)))
            for p in ("whole", "upper" if z >= median else "lower"):
                sums[p][0][i] += (z1 - z) / dt
                sums[p][1][i] += 1
        for p in parts:
            cs, cn = sums[p]
            n = sum(cn)
            common = sum(cs) / n if n else 0.0
            cycles[p].append([cs[i] / cn[i] - common if cn[i] else None for i in range(nx)])
    out = {}
    for p in parts:
        cols = []
        for i in range(nx):
            v = [c[i] for c in cycles[p] if c[i] is not None]
            m, e, n = mean_se(v)
            cols.append(m if n >= 3 and e is not None and abs(m) > 2.0 * e else 0.0)
        top = max(abs(c) for c in cols)
        bands = []
        for c in cols:
            if top == 0 or abs(c) < 0.15 * top:
                continue
            sign = 1 if c > 0 else -1
            if not bands or bands[-1] != sign:
                bands.append(sign)
        walls = "none" if not bands else (
            "down at the walls" if bands[0] < 0 and bands[-1] < 0 else
            "up at the walls" if bands[0] > 0 and bands[-1] > 0 else "one way at each wall")
        out[p] = (max(0, len(bands) - 1), walls)
    return out


ROLL_CASES = ["mixture-a", "mixture-a-30hz-g3.0", "mixture-a-40hz-g4.0", "mixture-b-30hz-g3.0",
              "table2-1000-6.3hz-g1.6"]


def rolls_depth(args):
    # the report's roll finder, reimplemented, over the whole depth (to check it against the
    # report's count, run by run), over the upper half of the bed and over the lower half;
    # Table 2 of 1000 at 6.3 Hz (rolls in most seeds) is the positive control
    values, folder = numbered(ROLL_CASES)

    rows, missing = [], []
    for v, vacuum, k, name, f, rj in found(args, values, folder, missing):
        a = analysed(args.vibrobed, f)
        conv = a["convection"]
        frames = analysed_frames(a, f)
        species = rj["scenario"]["species"]
        radius = {i: species[s]["diameter"] / 2 for i, (s, _, _) in frames[0][1].items()}
        width = rj["scenario"]["container"]["width"]
        r = rolls_by_depth(frames, radius, width, conv["cell_m"][0])
        rows.append(row_of(v, vacuum, k, name, rj, report_rolls=conv["rolls"],
                           report_walls=conv["walls"], whole_rolls=r["whole"][0],
                           whole_walls=r["whole"][1], upper_rolls=r["upper"][0],
                           upper_walls=r["upper"][1], lower_rolls=r["lower"][0],
                           lower_walls=r["lower"][1], any_upper=int(r["upper"][0] > 0),
                           any_whole=int(r["whole"][0] > 0)))
    return rows, missing, values, ["report_rolls", "whole_rolls", "upper_rolls", "lower_rolls",
                                   "any_whole", "any_upper"], dict(
        title="Rolls over the whole depth and in the upper half of the bed",
        xlabel="1 Mixture A 30/3.5 · 2 A 30/3 · 3 A 40/4 · 4 Mixture B 30/3 · 5 Table 2 (1000) 6.3 Hz",
        ylabel="share of seeds with a roll in the upper half", col="any_upper",
        log_x=False, hline=0.5)


GAS_CASES = [("mixture-a", 30.0, 3.5), ("mixture-a-30hz-g3.0", 30.0, 3.0),
             ("mixture-a-40hz-g4.0", 40.0, 4.0)]


def gas_speed(args):
    # the gas speed above the bed and inside it at 30 Hz, Γ 3.5 and 3, and 40 Hz, Γ 4 (the
    # base's peak velocity Aω = Γg/ω: 0.182, 0.156 and 0.156 m/s), with air, from each run's
    # analysis; the paired differences seed by seed in the printout
    values, folder = numbered([c for c, _, _ in GAS_CASES], vacuum_too=False)

    rows, missing = [], []
    for v, vacuum, k, name, f, rj in found(args, values, folder, missing):
        a = analysed(args.vibrobed, f)
        _, freq, gamma = GAS_CASES[v - 1]
        a_omega = gamma * 9.81 / (2 * math.pi * freq)
        above, inside = a["gas"]["speed_above_m_per_s"], a["gas"]["speed_inside_m_per_s"]
        rows.append(row_of(v, vacuum, k, name, rj, a_omega_m_per_s=a_omega,
                           speed_above_m_per_s=above, speed_inside_m_per_s=inside,
                           above_over_a_omega=above / a_omega, inside_over_a_omega=inside / a_omega))
    by = {(r["value"], r["seed"]): r["speed_above_m_per_s"] for r in rows}
    for (x, y) in ((3, 1), (3, 2), (2, 1)):
        d = [by[(x, k)] - by[(y, k)] for k in SEEDS if (x, k) in by and (y, k) in by]
        m, e, n = mean_se(d)
        if n:
            print(f"speed above, {GAS_CASES[x - 1][0]} less {GAS_CASES[y - 1][0]}, paired: "
                  f"{m:+.4f} ± {e:.4f} m/s ({n} pairs)")
    return rows, missing, values, ["a_omega_m_per_s", "speed_above_m_per_s", "speed_inside_m_per_s",
                                   "above_over_a_omega", "inside_over_a_omega"], dict(
        title="Mixture A with air: the gas speed above the bed",
        xlabel="1: 30 Hz, Γ 3.5 (Aω 0.182 m/s) · 2: 30 Hz, Γ 3 (0.156) · 3: 40 Hz, Γ 4 (0.156)",
        ylabel="mean gas speed above the bed, m/s", col="speed_above_m_per_s",
        log_x=False, hline=None)


STUDIES = {"tilt-held": tilt_held, "gas-speed": gas_speed, "rolls-depth": rolls_depth, "concentrates-scale": concentrates_scale, "tracer-path": tracer_path, "c200-width": c200_width, "t600-kn": t600_kn, "c600-9hz-20s": c600_9hz, "partition-geometry": partition}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", choices=sorted(STUDIES))
    p.add_argument("--runs", action="append", required=True, help="a folder of run folders (repeatable)")
    p.add_argument("--out", default="docs/studies", help="where NAME.csv and NAME.svg go")
    p.add_argument("--vibrobed", default="target/release/vibrobed")
    p.add_argument("--seeds", type=int, default=2, help="seeds expected at each value (a missing one is named)")
    args = p.parse_args()
    rows, missing, values, cols, plot = STUDIES[args.study](args)
    os.makedirs(args.out, exist_ok=True)
    write_csv(os.path.join(args.out, args.study + ".csv"), rows)
    svg(os.path.join(args.out, args.study + ".svg"), plot["title"], plot["xlabel"], plot["ylabel"],
        summary(rows, plot["col"], values), log_x=plot["log_x"], hline=plot["hline"])
    print_table(rows, cols, values)
    for m in missing:
        print(f"left out: {m}" if "(" in m else f"missing: {m} (not run, or not found under --runs)")


if __name__ == "__main__":
    main()
