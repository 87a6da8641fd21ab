#!/usr/bin/env python3
"""The checks of scripts/test-web.sh (the standard library only).

  web_check.py compare WEB_LINE RUN_DIR EARLY_DIR
      The page's test line (`vibrobed-web {json}`) against the last series row of
      `vibrobed run` of the same scenario, seed and steps on the CPU backend, within the
      tolerances of the GPU-against-CPU tests (tests/gpu.rs: positions within 1e-3 d, kinetic
      energy within 1 %): kinetic energy within 1 %, bed height within 1e-3 d, delta within
      2e-3 d / bed height (positions within 1e-3 d move each species' mean height by at most
      that), the same step count, t and settling time; and every particle's position and
      velocity at the page's early step against the last snapshot of EARLY_DIR, a native run
      of that many steps (`particles` says the tolerances).
  web_check.py pixels DRAWN_LINE SCREENSHOT
      The live page's screenshot shows the bed: each species' pixels in the canvas (an edge
      pixel blended with the white background counts as the share of the colour it holds),
      within 20 % of count x pi (d/2 x scale)^2 (the tracer, drawn green, left out).
  web_check.py shaders OUT
      Every WGSL module compiled by the browser without an error.
  web_check.py refused OUT
      A bed too large for the adapter got a message naming the limit, and no result.
"""

import csv
import json
import math
import struct
import sys
import zlib


def line_json(text, prefix):
    for line in text.splitlines():
        if line.startswith(prefix + " "):
            return json.loads(line[len(prefix) + 1:])
    sys.exit(f"error: no '{prefix}' line in the browser's output")


def compare(web_text, run_dir, early_dir):
    web = line_json(web_text, "vibrobed-web")
    run = json.load(open(f"{run_dir}/run.json"))
    with open(f"{run_dir}/series.csv") as f:
        last = list(csv.DictReader(f))[-1]
    dmin = min(s["diameter"] for s in run["scenario"]["species"])
    height = float(last["bed_height"])
    checks = [
        ("steps", web["steps"], run["steps"], 0.0, "exact"),
        ("settle_time_s", web["settle_time"], run["settle_time_s"], 1e-9, "absolute, s"),
        ("t_s", web["t"], float(last["t"]), 1e-9 + 1e-6 * abs(web["t"]), "absolute, s"),
        ("kinetic_energy_J", web["kinetic_energy"], float(last["kinetic_energy"]),
         0.01 * abs(float(last["kinetic_energy"])), "1 %"),
        ("bed_height_m", web["bed_height"], height, 1e-3 * dmin, "1e-3 d"),
        ("delta", web["delta"], float(last["segregation_index"]), 2e-3 * dmin / height,
         "2e-3 d / bed height"),
    ]
    print(f"page: {web['adapter']}, {web['executor']}; native: {run['device']}")
    print(f"{'figure':18} {'browser':>16} {'native cpu':>16} {'|diff|':>10} {'tolerance':>10}")
    ok = True
    for name, a, b, tol, how in checks:
        diff = abs(a - b)
        good = diff <= tol
        ok &= good
        print(f"{name:18} {a:16.9g} {b:16.9g} {diff:10.3g} {tol:10.3g} ({how}){'' if good else '  FAILS'}")
    return particles(web, early_dir, dmin) and ok


def last_snapshot(run_dir):
    """The run's last snapshot: its time, s, and each particle's x, z (m, the whole centre),
    vx, vz (m/s), omega (rad/s) and radius (m), in the order of its ids."""
    import glob
    path = sorted(glob.glob(f"{run_dir}/snapshots/snapshot-*.csv"))[-1]
    with open(path) as f:
        lines = f.read().splitlines()
    head = dict(kv.split("=") for kv in lines[1].lstrip("# ").split())
    rows = sorted(csv.DictReader(lines[2:]), key=lambda r: int(r["id"]))
    state = [(float(r["x"]) + float(r["x_lo"]), float(r["z"]) + float(r["z_lo"]),
              float(r["vx"]), float(r["vz"]), float(r["omega"]), float(r["radius"])) for r in rows]
    return float(head["t"]), state


def particles(web, run_dir, dmin):
    """Every particle's position and velocity at the page's `early` step (500 after the start of
    shaking: the horizon of tests/gpu.rs's GPU-against-CPU test) against the last snapshot of a
    native run of as many steps: positions within 1e-3 d (that test's tolerance; the bed is
    chaotic, so a difference of rounding grows with the steps, which is why the comparison is
    made at the test's horizon and the aggregates at the end); velocities, and ω times the
    radius, within 5 % of the bed's rms speed (that test holds the bed's kinetic energy to 1 %;
    one particle in a contact whose forces round differently carries more than the bed's mean:
    with air, where the GPU's gas solve rounds otherwise, the largest measured is about 1 % of
    the rms speed for Mixture A after 500 steps; in vacuum 10⁻⁸ of the tolerance)."""
    t, native = last_snapshot(run_dir)
    s = (web.get("early") or {}).get("state")
    if s is None:
        print("particles: the page's line has no state")
        return False
    page = [tuple(s[5 * i:5 * i + 5]) for i in range(len(s) // 5)]
    v_rms = math.sqrt(sum(b[2] ** 2 + b[3] ** 2 for b in native) / max(len(native), 1))
    v_tol = 0.05 * v_rms
    worst = {"position": (0.0, -1), "velocity": (0.0, -1), "omega r": (0.0, -1)}
    bad = 0
    for i, (a, b) in enumerate(zip(page, native)):
        dpos = math.hypot(a[0] - b[0], a[1] - b[1]) / dmin
        dv = math.hypot(a[2] - b[2], a[3] - b[3]) / v_tol
        dw = abs(a[4] - b[4]) * b[5] / v_tol
        for k, x in (("position", dpos / 1e-3), ("velocity", dv), ("omega r", dw)):
            if x > worst[k][0]:
                worst[k] = (x, i)
        bad += dpos > 1e-3 or dv > 1 or dw > 1
    te = web["early"]["t"]
    good = len(page) == len(native) and abs(t - te) <= 1e-9 + 1e-6 * abs(t) and bad == 0
    print(f"particles at step {web['early']['steps']}: {len(page)} on the page (t = {te:.9g} s), "
          f"{len(native)} in the native snapshot at t = {t:.9g} s; "
          f"{bad} outside the tolerances")
    for k, (x, i) in worst.items():
        print(f"  largest {k} difference: {x:.3g} of its tolerance (particle {i})")
    print(f"  (positions 1e-3 d = {1e-3 * dmin:.3g} m; velocities and ω r 5 % of the bed's rms "
          f"speed {v_rms:.3g} m/s = {v_tol:.3g} m/s){'' if good else '  FAILS'}")
    return good


def png_rgb(path):
    """Pixels of an 8-bit RGB or RGBA PNG as rows of (r, g, b)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    at, idat, w = 8, b"", None
    while at < len(data):
        n, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour in (2, 6), f"PNG depth {depth} colour type {colour}"
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        at += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev, at = [], bytearray(stride), 0
    for _ in range(h):
        f, line = raw[at], bytearray(raw[at + 1:at + 1 + stride])
        at += 1 + stride
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[i:i + 3]) for i in range(0, stride, bpp)])
        prev = line
    return rows


def pixels(drawn_text, shot):
    drawn = line_json(drawn_text, "vibrobed-web-drawn")
    rows = png_rgb(shot)
    x0, y0, w, h = (int(round(v)) for v in drawn["canvas"])
    colours = [tuple(int(c[i:i + 2], 16) for i in (1, 3, 5)) for c in drawn["colours"]]
    # a pixel's cover by a species: where it lies on the line from the white background to
    # the species' colour (an edge pixel, blended by the antialiasing, counts in part)
    found = [0.0] * len(colours)
    for y in range(max(y0, 0), min(y0 + h, len(rows))):
        for px in rows[y][max(x0, 0):x0 + w]:
            if px == (255, 255, 255):
                continue
            for k, c in enumerate(colours):
                d = [255 - c[i] for i in range(3)]
                e = [255 - px[i] for i in range(3)]
                alpha = sum(d[i] * e[i] for i in range(3)) / sum(x * x for x in d)
                off = math.sqrt(sum((e[i] - alpha * d[i]) ** 2 for i in range(3)))
                if 0.0 < alpha <= 1.05 and off <= 24:
                    found[k] += min(alpha, 1.0)
                    break
    scale = drawn["scale_px_per_m"]
    ok = True
    print(f"screenshot {len(rows[0])} x {len(rows)}, canvas {w} x {h} at ({x0}, {y0}), "
          f"{scale:.0f} px/m, {drawn['adapter']}")
    for k, c in enumerate(drawn["colours"]):
        n = drawn["counts"][k] - (1 if drawn["tracer_species"] == k else 0)
        want = n * math.pi * (drawn["diameters"][k] / 2 * scale) ** 2
        good = want > 0 and abs(found[k] - want) <= 0.2 * want
        ok &= good
        print(f"species {k} {c}: {found[k]:.0f} pixels' worth, {n} particles predict {want:.0f} "
              f"({100 * (found[k] / want - 1):+.1f} %, tolerance 20 %){'' if good else '  FAILS'}")
    return ok


def shaders(text):
    d = line_json(text, "vibrobed-web-shaders")
    print(f"{d['compiled']} modules compiled by the browser, {len(d['failed'])} with errors")
    for f in d["failed"]:
        print(f"  {f['name']}: {f['errors'][0][:300]}")
    return d["compiled"] > 0 and not d["failed"]


def refused(text):
    """The page refused the bed with a message naming the limit (no result line, no hang)."""
    err = line_json(text, "vibrobed-web-error")["error"]
    print(f"the page said: {err[:300]}")
    return "vibrobed-web {" not in text and "max_" in err


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "compare" and len(sys.argv) == 5:
        sys.exit(0 if compare(open(sys.argv[2]).read(), sys.argv[3], sys.argv[4]) else 1)
    if what == "pixels" and len(sys.argv) == 4:
        sys.exit(0 if pixels(open(sys.argv[2]).read(), sys.argv[3]) else 1)
    if what == "shaders" and len(sys.argv) == 3:
        sys.exit(0 if shaders(open(sys.argv[2]).read()) else 1)
    if what == "refused" and len(sys.argv) == 3:
        sys.exit(0 if refused(open(sys.argv[2]).read()) else 1)
    sys.exit(__doc__)
