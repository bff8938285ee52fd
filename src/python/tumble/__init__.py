"""Tumble: rigid bodies by implicit Newton steps on SO(3).

    import tumble
    sim = tumble.Simulation.from_file("scenes/tumbling_box.json")
    report = sim.step(100)
    print(sim.time, sim.positions, sim.energy()["total"])

See docs/python.md for the whole interface.
"""
from ._tumble import SceneError, Simulation, StepReport, __version__, so3

__all__ = ["SceneError", "Simulation", "StepReport", "so3", "__version__"]
