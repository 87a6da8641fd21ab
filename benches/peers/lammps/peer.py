"""Helper of compare.sh: `prepare WORK SEED` writes LAMMPS's data file and variables from
vibrobed's fill and run of that seed; `table WORK N` prints both codes' figures (LAMMPS twice:
`pair_style granular` and the faster `gran/hooke/history`) and whether the two LAMMPS runs
agree within the seed-to-seed spread."""
import csv, json, math, re, sys

def snapshot(path):
    with open(path) as f:
        rows = [l for l in f if not l.startswith("#")]
    return list(csv.DictReader(rows))

def prepare(work, seed):
    parts = snapshot(f"{work}/fill{seed}/snapshots/snapshot-000000.csv")
    run = json.load(open(f"{work}/vb{seed}/run.json"))
    d = run["derived"]
    sc = run["scenario"]
    with open(f"{work}/fill{seed}.data", "w") as f:
        f.write(f"vibrobed fill, seed {seed}\n\n{len(parts)} atoms\n2 atom types\n")
        f.write(f"0.0 {sc['container']['width']} xlo xhi\n0.0 {sc['container']['height']} ylo yhi\n-0.001 0.001 zlo zhi\n\nAtoms # sphere\n\n")
        for p in parts:
            k = int(p["species"])
            rho = sc["species"][k]["density"]
            x = float(p["x"]) + float(p["x_lo"])
            z = float(p["z"]) + float(p["z_lo"])
            f.write(f"{int(p['id']) + 1} {k + 1} {2 * float(p['radius']):.9e} {rho} {x:.12e} {z:.12e} 0.0\n")
    # LAMMPS's tsuji damping: C = α(e) √(m_eff k_n) with α from its fit in e; vibrobed's
    # C = 2γ √(m_ij K): pass the e whose α is 2γ
    gamma = sc["contact"]["particle"]["damping_ratio"]
    alpha = lambda c: (1.2728 - 4.2783 * c + 11.087 * c**2 - 22.348 * c**3 + 27.467 * c**4
                       - 18.022 * c**5 + 4.8218 * c**6)
    lo, hi = 1e-6, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if alpha(mid) > 2 * gamma else (lo, mid)
    e = 0.5 * (lo + hi)
    dt = d["delta_t_s"]
    settle = max(1, round(run["settle_time_s"] / dt))
    shake = run["steps"]
    m = d["species_masses_kg"]
    # gran/hooke/history's damping per unit effective mass, γ_n = C / m_ij, for a glass pair
    k_n = sc["contact"]["particle"]["k_n"]
    gn = 2 * gamma * math.sqrt(k_n / (0.5 * m[0]))
    v = dict(data=f"fill{seed}.data", dt=dt, m1=m[0], m2=m[1], settle=settle, shake=shake,
             amp=d["amplitude_m"], period=1.0 / sc["vibration"]["frequency"], e=e,
             out=f"avg{seed}.txt", gn=gn, outh=f"avgh{seed}.txt")
    open(f"{work}/vars{seed}.txt", "w").write(" ".join(f"-var {k} {x}" for k, x in v.items()))

def vibrobed(work, seed):
    rows = list(csv.DictReader(open(f"{work}/vb{seed}/series.csv")))
    run = json.load(open(f"{work}/vb{seed}/run.json"))
    mean = lambda c: sum(float(r[c]) for r in rows) / len(rows)
    return dict(ke=mean("kinetic_energy"), zg=mean("z_mean_glass"), zb=mean("z_mean_bronze"),
                delta=run["settled"]["segregation_index"], rate=run["particle_steps_per_second"],
                device=run["device"])

def lammps(work, seed, style=""):
    """LAMMPS's figures of a seed: `style` "" for pair granular, "h" for gran/hooke/history."""
    vals = [list(map(float, l.split())) for l in open(f"{work}/avg{style}{seed}.txt") if not l.startswith("#")]
    mean = lambda k: sum(v[k] for v in vals) / len(vals)
    log = open(f"{work}/lmp{style}{seed}.log").read()
    s = re.search(r"Step +v_zg0 +v_zb0 +v_zall0 *\n *\d+ +(\S+) +(\S+) +(\S+)", log)
    zg, zb, za = map(float, s.groups())
    loops = re.findall(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    t, procs, steps, atoms = loops[-1]
    return dict(ke=mean(1), zg=mean(2), zb=mean(3), delta=(zb - zg) / (2 * za),
                rate=int(steps) * int(atoms) / float(t), device=f"LAMMPS, {procs} process")

def sd(xs):
    m = sum(xs) / len(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else float("nan")

def table(work, n):
    rows = [(vibrobed(work, s), lammps(work, s), lammps(work, s, "h")) for s in range(1, n + 1)]
    keys = [("ke", "kinetic energy, J", "{:.4e}"), ("zg", "glass centre above the base, m", "{:.5e}"),
            ("zb", "bronze centre above the base, m", "{:.5e}"), ("delta", "settled Δ", "{:+.4f}"),
            ("rate", "particle-steps/s (shaking)", "{:.3e}")]
    print(f"Mixture A in vacuum, rolling friction 0, 1 s of shaking, seeds 1-{n}")
    print(f"vibrobed: {rows[0][0]['device']}; LAMMPS: {rows[0][1]['device']}; "
          "LAMMPS granular: pair_style granular, skin 0.1 d, averages every 10 steps; "
          "LAMMPS hooke: pair_style gran/hooke/history, skin 0.2 d, averages every 100 steps\n")
    rel = lambda a, b: f"{100 * (a / b - 1):+.1f} %"
    print("| observable | seed | vibrobed | LAMMPS granular | LAMMPS hooke | vibrobed / granular − 1 | vibrobed / hooke − 1 |")
    print("|---|---|---|---|---|---|---|")
    for k, label, fmt in keys:
        for s, (a, b, c) in enumerate(rows, 1):
            d1, d2 = ("—", "—") if k == "delta" else (rel(a[k], b[k]), rel(a[k], c[k]))
            print(f"| {label} | {s} | {fmt.format(a[k])} | {fmt.format(b[k])} | {fmt.format(c[k])} | {d1} | {d2} |")
        ma, mb, mc = (sum(r[j][k] for r in rows) / n for j in range(3))
        if k == "delta":
            d1, d2 = f"{ma - mb:+.4f}", f"{ma - mc:+.4f}"
        else:
            d1, d2 = rel(ma, mb), rel(ma, mc)
        print(f"| {label} | mean | {fmt.format(ma)} | {fmt.format(mb)} | {fmt.format(mc)} | {d1} | {d2} |")
    # the two LAMMPS settings' physics: the difference of their means against the spread
    # from seed to seed (the sample standard deviation of one seed's figure, each setting)
    print("\n| observable | LAMMPS hooke − granular, mean | seed-to-seed s.d., granular | s.d., hooke | within one s.d. |")
    print("|---|---|---|---|---|")
    for k, label, fmt in keys[:4]:
        b, c = [r[1][k] for r in rows], [r[2][k] for r in rows]
        diff = sum(c) / n - sum(b) / n
        spread = max(sd(b), sd(c))
        within = "—" if n < 2 else "yes" if abs(diff) <= spread else "no"
        print(f"| {label} | {fmt.format(diff)} | {fmt.format(sd(b))} | {fmt.format(sd(c))} | {within} |")
    rate = lambda j: sum(r[j]["rate"] for r in rows)
    print(f"\nspeed: vibrobed / LAMMPS hooke = {rate(0) / rate(2):.2f}; "
          f"vibrobed / LAMMPS granular = {rate(0) / rate(1):.2f}; "
          f"LAMMPS hooke / granular = {rate(2) / rate(1):.2f}")

if __name__ == "__main__":
    if sys.argv[1] == "prepare":
        prepare(sys.argv[2], int(sys.argv[3]))
    else:
        table(sys.argv[2], int(sys.argv[3]))
