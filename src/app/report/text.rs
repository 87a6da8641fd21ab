//! The report's fixed text: how it judges (the header) and each threshold with its reason,
//! fixed before the runs it judges.

pub(super) const HEADER: &str = "# The paper's cases, phenomenon by phenomenon

Made by `vibrobed report` from real runs: each case (`vibrobed run scenarios/<case>.toml
--backend cpu --duration T`, T the seed's duration) and its `-vacuum` twin, with the scenario's
seed and, for the others, a copy of the scenario with `seed = K` (folders `<case>.seedK`), each
run analysed by `vibrobed analyze` (docs/analysis.md). For each phenomenon the seed states for
a case, one figure of the analysis judges it: the table gives its mean ± standard error over
the seeds (the count in brackets) with air and in vacuum, and the verdict with air —
**agrees** only where the 95 % interval of the mean (Student's t over the seeds) lies wholly on
the seed's side of the threshold, **undecided** where it straddles it (one seed gives no
interval), **differs** where it lies wholly on the other side. The rolls, a small count that a
box bounds (one or two in most seeds, with no spread for Student's t), are judged by the share
of the seeds that show at least one, with its exact interval (Clopper & Pearson 1934): six
seeds of six are needed to agree that most seeds show one. *air − vacuum* is the mean of the paired
differences, seed by seed (a seed fills the same bed with and without air, so each pair differs
by the air alone), with its standard error and the number of pairs; the air changes a figure
where the 95 % interval of that mean (Student's t over the pairs) excludes 0, for a count where
the exact sign test over the pairs gives p < 0.05 (which takes six pairs all one way). A seed
run one way only is in the means but not in the pairs. A run the health check stopped is
judged with its figures up to the stop and counted as stopped; no run is replaced by another
seed. A case is judged from runs of one analysis version (analysis.json `analysis_version`),
its runs with air's newest; a run analysed otherwise is listed as left out.

Each verdict is a 95 % statement on its own: over the 40-odd verdicts here one in twenty
could fall on the wrong side by chance alone, so a single verdict that rests on an interval
just clearing its threshold is weaker evidence than the count of them suggests (no correction
for the many comparisons is applied; the seeds a verdict would need, listed below the table,
say how close each undecided one is). Each run's figures are kept in
`results/runs/<run>.json` (its run.json and the figures the verdicts read) and the first seed's
pictures in `results/`, so a report made later takes these runs from there beside its new
seeds.

";

pub(super) const THRESHOLDS: &str = "
## The thresholds and why

Each was fixed, with its reason, before the runs it judges were analysed.

- **Δ̄ (layering), ±0.05.** Δ = (z̄_heavy − z̄_light)/H_bed over the second half of the run. The
  settled start of Mixture A is even to |Δ(0)| < 0.005 over seeds 1–16 (tests/fill.rs; the
  beds of two sizes start further off, each case's section gives its Δ(0)), so 0.05 is ten
  times that offset and about a tenth of full separation (Δ ≈ 0.5): a bed within ±0.05 shows
  no clear-cut layers; one above +0.05 has the heavy species on top.
- **Local concentrates, 0.05.** Danckwerts' intensity of segregation (1952) of the time-mean
  heavy fraction over 3 d cells (the strobe snapshots averaged, as the seed's pictures are),
  less the same with the species relabelled at random among the particles of one row of
  cells (by their mean height), each keeping its new label all along: a bed in flat layers, a
  mixing bed or a random one at rest scores 0, pure clusters side by side near 1
  (core/src/measure/analysis/concentrates.rs: layered −0.013, mixing −0.0003, frozen random −0.010,
  clusters 0.89). 0.05 is 5 % of the way from no concentrates to pure ones.
- **Concentrates steadier later, 0.** The same excess over the second half of the snapshots
  less over the first: concentrates that come and go average away in a half's mean field, and
  those that hold stand out, so a positive difference (its whole interval above 0) is the
  seed's \"less stable … in the initial stages\", \"stable … as the simulation time progressed\".
- **Convection, most seeds.** The drift field's rolls, counted where a column's mean
  vertical drift over the cycles lies beyond two standard errors of the cycle-to-cycle
  scatter (each cycle one sample, the whole bed's drift in that cycle taken out: a noise field
  gives none, tests/analysis.rs); the seed's convection is there where more than half of the
  seeds show at least one roll.
- **Heaping or tilting, 2°.** The larger of |heap| and |tilt| of the time-mean surface
  profile (the seed's pictures are time averages; a snapshot's rough surface and a tilt that
  flips average away, and a valley counts as a heap of the other sign). One particle's height
  over the 50 d width is 1.1°.
- **A stable tilt, 2°, held 80 % of the time.** |tilt| of the time-mean surface above 2°,
  and the tilt the same way in more than 80 % of the strobe snapshots (a level surface gives
  about 0.5; 0.8 is a tilt kept four snapshots in five). \"Never a stable tilt\" (40 Hz) is
  the latter below 0.8.
- **Layer separation, in 10 % of the snapshots, in two readings.** The abstract names it
  without a picture: read as a void layer inside the bed (a run of bins under a quarter of
  the median packing fraction between dense bins, docs/analysis.md), and as a heavy band
  lifted off the light one (such a void with a heavy number fraction above it at least 0.2
  over that below it). Each is judged; a void in a tenth of the snapshots is a layer the
  bed shows again and again, not once.
- **Air near the surface, 1 % of Aω.** The mean gas speed in the cells above the bed, over
  the base's peak speed Aω; the gas is at rest in a still container. **Air stronger at 40
  Hz**: the same speed in m/s at 40 Hz, Γ 4 less at 30 Hz, Γ 3.5, seed by seed, above 0.
- **Air from various points, 1.5 channels.** In each gas grid where the air rises into the
  bed faster than 1 % of Aω, the runs of neighbouring columns along the bed's bottom where it
  rises at least a quarter of the row's fastest (docs/analysis.md, `gas.inflow`); the seed's
  \"various locations\" is more than one: a mean above 1.5 channels a grid has two or more in
  most of them.
- **The tracer near the walls, 0.5.** The share of the strobe snapshots with the tracer's
  centre within 5 d of a side wall (the seed: \"the majority of the green tracer particle
  movements … very close to the container boundaries\"); a particle that goes wherever the bed
  goes is there about a fifth of the time (analysis.json `tracer.baseline`).
- **Top and bottom, 0.1.** The heavy number fraction of the top and of the bottom quarter
  of the particles each exceed the middle half's by 0.1 (three binomial spreads of a
  quarter's fraction for 600 particles is 0.11).
- **Chamber separation, 0.2; by 1 s.** The species' final shares of one chamber differ by
  more than 0.2 (the separation the seed shows by 4 s leaves most of one species in the other
  chamber); and the first time they do so is before 1 s (the seed's Fig. 11b–c, at 0.6 and 1.0
  s; a run whose chambers never separate counts its whole length).

Where a case is not reproduced, what we can say of the cause: the seed's container
dimensions were in a lost figure (25 mm × 50 mm assumed, SPEC §6) and its gas grid is only
sketched (4-diameter cells assumed here); how far the air lifts the heavy species depends on the
drag between air and bed, and so on the bed's depth, its permeability and the cell, which we
could not match to the seed's. Whether a 3D slab or another gas cell changes the outcome we
have not measured.
";
