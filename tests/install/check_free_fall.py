"""Checks the installed package and the example program's last output line against free fall's
closed form. Usage: check_free_fall.py SCENE "step time kinetic potential total"."""
import math
import sys

import tumble

scene, line = sys.argv[1], sys.argv[2].split()
sim = tumble.Simulation.from_file(scene)
sim.step(sim.steps)
n, h = sim.steps, sim.time_step
v = [2.0, 0.0, 5.0 - 9.81 * n * h]  # scenes/free_fall.json: v_0 = (2, 0, 5), g = 9.81
mass = 7800 * 4.0 / 3.0 * math.pi * 0.05**3
assert all(abs(a - b) < 1e-12 for a, b in zip(sim.velocities[0], v)), sim.velocities
kinetic = 0.5 * mass * sum(c * c for c in v)
assert abs(sim.energy()["kinetic"] - kinetic) < 1e-9 * kinetic
assert int(line[0]) == n and abs(float(line[2]) - kinetic) < 1e-8 * kinetic, line
print(f"installed package and example agree with the closed form: kinetic {kinetic:.9g} J")
