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


STUDIES = {"c200-width": c200_width, "t600-kn": t600_kn, "c600-9hz-20s": c600_9hz, "partition-geometry": partition}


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
