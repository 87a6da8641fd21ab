"""A short case from Python: Mixture A with air at 40 Hz for 0.2 s, its segregation index
Δ(t) and the last state, plotted with matplotlib when it is installed.

    pip install ./python matplotlib
    python docs/python-example.py            # writes python-example.png (about a minute)
"""

from pathlib import Path

import vibrobed

root = Path(__file__).resolve().parents[1]
scenario = vibrobed.Scenario.load(root / "scenarios" / "mixture-a.toml")
scenario.vibration.frequency = 40.0               # Γ stays 3.5: the amplitude follows
print(f"A = {scenario.check()['amplitude_m'] * 1e3:.3f} mm at 40 Hz")

sim = vibrobed.Simulation(scenario, backend="auto")
print(f"settled in {sim.settle():.3f} s on {sim.device[1]}")
sim.advance(0.2)
series, state = sim.series(), sim.state()
print(f"Δ after {sim.time:.2f} s: {series['segregation_index'][-1]:+.4f}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no picture (pip install matplotlib)")
    raise SystemExit(0)

fig, (ax, bed) = plt.subplots(1, 2, figsize=(10, 4.5), gridspec_kw={"width_ratios": [2, 1]})
ax.plot(series["t"], series["segregation_index"], color="tab:red")
ax.axhspan(-0.05, 0.05, color="tab:green", alpha=0.2, label="mixed, |Δ| ≤ 0.05")
ax.set_xlabel("t, s")
ax.set_ylabel("segregation index Δ")
ax.legend()
colours = ["#3060ff", "#e03020"]
z = (state["z"] - state["base_z"]) * 1e3
for k, name in enumerate(["glass", "bronze"]):
    on = state["species"] == k
    bed.scatter(state["x"][on] * 1e3, z[on], s=6, color=colours[k], label=name)
bed.set_aspect("equal")
bed.set_xlim(0, 25)
bed.set_ylim(0, 25)
bed.set_xlabel("x, mm")
bed.set_ylabel("z above the base, mm")
bed.legend(loc="upper right")
fig.suptitle(f"Mixture A at 40 Hz, Γ = 3.5, t = {sim.time:.2f} s")
fig.tight_layout()
fig.savefig("python-example.png", dpi=120)
print("python-example.png written")
