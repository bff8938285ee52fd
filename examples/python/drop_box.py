"""Drops the box of scenes/box_on_ground.json and prints its energy every 0.1 s; plots it with
matplotlib when that is installed. Run from the repository root:

    PYTHONPATH=build/python /usr/bin/python3 examples/python/drop_box.py
"""
import tumble

sim = tumble.Simulation.from_file("scenes/box_on_ground.json",
                                  overrides={"bodies[0].position": [0, 0, 0.5], "duration": 1.0})
times, totals = [], []
print(f"{'t (s)':>6} {'height (m)':>11} {'kinetic (J)':>12} {'total (J)':>10} {'min gap (m)':>12}")
while sim.step_index < sim.steps:
    report = sim.step(10)
    if not report.converged:
        raise SystemExit(f"step {sim.step_index}: {report.message}")
    e = sim.energy()
    times.append(sim.time)
    totals.append(e["total"])
    print(f"{sim.time:6.2f} {sim.positions[0, 2]:11.6f} {e['kinetic']:12.6f} {e['total']:10.6f} "
          f"{e['min_gap']:12.3g}")
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    pass
else:
    plt.plot(times, totals)
    plt.xlabel("time (s)")
    plt.ylabel("total energy (J)")
    plt.savefig("drop_box_energy.png")
    print("wrote drop_box_energy.png")
