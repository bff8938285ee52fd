"""The Python Simulation against the CLI (bitwise), its state interface and its errors."""
import os
import signal
import threading

import numpy as np
import pytest

import tumble
from conftest import load_json, read_csv, run_cli

TRAJECTORY = ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"]


def state_rows(sim):
    """The trajectory.csv columns of the current state, one list per body."""
    return np.hstack([sim.positions, sim.orientations, sim.velocities,
                      sim.angular_velocities])


def expect_same_as_csv(sim, rows, step):
    mine = state_rows(sim)
    theirs = [r for r in rows if int(r["step"]) == step]
    assert [r["body"] for r in theirs] == sim.body_names
    for body, row in enumerate(theirs):
        # 17 significant digits round-trip: equal floats, not close ones.
        assert [float(row[c]) for c in TRAJECTORY] == list(mine[body]), (step, row["body"])
        assert float(row["time"]) == sim.time


@pytest.mark.parametrize("scene,arguments", [
    ("tumbling_box.json", ["--steps", "300"]),
    ("double_pendulum.json", ["--steps", "200"]),
    ("box_on_ground.json", ["--steps", "120"]),
])
def test_stepping_gives_the_cli_states_bitwise(cli, scenes, tmp_path, scene, arguments):
    path = os.path.join(scenes, scene)
    done = run_cli(cli, path, tmp_path, *arguments, "--set", "output.every=1")
    assert done.returncode == 0, done.stderr
    rows = read_csv(tmp_path / "trajectory.csv")
    sim = tumble.Simulation.from_file(path, overrides={"output.every": 1})
    expect_same_as_csv(sim, rows, 0)
    steps = int(arguments[1])
    for step in range(1, steps + 1):
        assert sim.step().converged
        expect_same_as_csv(sim, rows, step)


@pytest.mark.parametrize("seed", ["3", "11"])
def test_generated_pile_bitwise_and_run_files(cli, random_scene, tmp_path, seed):
    scene = random_scene("pile", "--bodies", "6", "--seed", seed, "--duration", "0.25")
    done = run_cli(cli, scene, tmp_path / "cli")
    assert done.returncode == 0, done.stderr
    sim = tumble.Simulation.from_file(scene)
    summary = sim.run(str(tmp_path / "py"))
    assert summary["status"] == "completed" and summary["steps"] == sim.steps
    # The same files: trajectory.csv byte for byte, energy.csv but for step_seconds.
    assert (tmp_path / "cli" / "trajectory.csv").read_bytes() == \
        (tmp_path / "py" / "trajectory.csv").read_bytes()
    cli_energy = read_csv(tmp_path / "cli" / "energy.csv")
    py_energy = read_csv(tmp_path / "py" / "energy.csv")
    assert len(cli_energy) == len(py_energy) == sim.steps + 1
    for a, b in zip(cli_energy, py_energy):
        a.pop("step_seconds"), b.pop("step_seconds")
        assert a == b
    cli_run = load_json(tmp_path / "cli" / "run.json")
    py_run = load_json(tmp_path / "py" / "run.json")
    assert py_run["status"] == cli_run["status"] == "completed"
    assert py_run["settings"] == cli_run["settings"]
    assert py_run["totals"]["newton_iterations"] == cli_run["totals"]["newton_iterations"]


def test_from_dict_is_from_file(random_scene):
    scene = random_scene("pile", "--bodies", "4", "--seed", "5", "--duration", "0.1")
    a = tumble.Simulation.from_file(scene)
    b = tumble.Simulation.from_dict(load_json(scene))
    a.step(6)
    b.step(6)
    assert np.array_equal(state_rows(a), state_rows(b))
    assert a.energy() == {**b.energy(), "step_seconds": a.energy()["step_seconds"]}


def test_overrides_apply_like_set(scenes):
    path = os.path.join(scenes, "tumbling_box.json")
    sim = tumble.Simulation.from_file(path, overrides={"time_step": 0.004, "duration": 0.4})
    assert sim.time_step == 0.004 and sim.steps == 100
    sim.step(3)
    assert sim.step_index == 3 and sim.time == pytest.approx(0.012, rel=1e-15)


def test_energy_has_the_energy_csv_columns(cli, scenes, tmp_path):
    path = os.path.join(scenes, "double_pendulum.json")
    assert run_cli(cli, path, tmp_path, "--steps", "5").returncode == 0
    header = (tmp_path / "energy.csv").read_text().splitlines()[0].split(",")
    sim = tumble.Simulation.from_file(path)
    sim.step(5)
    energy = sim.energy()
    assert list(energy) == header
    last = read_csv(tmp_path / "energy.csv")[-1]
    for column in header:
        if column != "step_seconds":
            assert float(last[column]) == energy[column], column
    assert isinstance(energy["newton_iterations"], int) and isinstance(energy["step"], int)


def test_set_state_round_trip_and_restart(random_scene):
    # Hulls and capsules of a generated pile: their centres of mass are off the shape origin,
    # so the frame conversion (origin <-> centre of mass) is exercised.
    scene = random_scene("pile", "--bodies", "5", "--seed", "8", "--duration", "0.2")
    a = tumble.Simulation.from_file(scene)
    a.step(10)
    b = tumble.Simulation.from_file(scene)
    b.set_state(positions=a.positions, orientations=a.orientations, velocities=a.velocities,
                angular_velocities=a.angular_velocities)
    assert np.allclose(state_rows(b), state_rows(a), rtol=0, atol=1e-14)
    a.step(10)
    b.step(10)
    assert np.allclose(state_rows(b), state_rows(a), rtol=0, atol=1e-9)


def test_set_state_subset_moves_a_free_body(scenes):
    sim = tumble.Simulation.from_file(os.path.join(scenes, "tumbling_box.json"))
    before = state_rows(sim)
    velocity = np.array([[0.5, -0.25, 2.0]])
    sim.set_state(velocities=velocity)
    assert np.array_equal(sim.velocities, velocity)
    assert np.array_equal(sim.positions, before[:, :3])
    sim.step(10)  # no gravity in this scene: the origin moves at the set velocity
    centre = sim.positions[0]
    assert np.allclose(centre, 10 * sim.time_step * velocity[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("change,message", [
    (dict(positions=np.zeros((2, 3))), "shape"),
    (dict(velocities=[[np.nan, 0, 0]]), "not finite"),
    (dict(orientations=[[2.0, 0, 0, 0]]), "unit quaternion"),
])
def test_set_state_rejects_bad_values_and_keeps_the_state(scenes, change, message):
    sim = tumble.Simulation.from_file(os.path.join(scenes, "tumbling_box.json"))
    before = state_rows(sim)
    with pytest.raises(ValueError, match=message):
        sim.set_state(**change)
    assert np.array_equal(state_rows(sim), before)


def test_set_state_rejects_penetration_and_fixed_bodies(scenes):
    sim = tumble.Simulation.from_file(os.path.join(scenes, "box_on_ground.json"))
    before = state_rows(sim)
    sunk = sim.positions.copy()
    sunk[:, 2] -= 1.0
    with pytest.raises(ValueError, match="intersection"):
        sim.set_state(positions=sunk)
    assert np.array_equal(state_rows(sim), before)
    # bullet_wall.json: a fixed wall (body "wall") and a fast sphere.
    wall = tumble.Simulation.from_file(os.path.join(scenes, "bullet_wall.json"))
    index = wall.body_names.index("wall")
    moved = wall.positions.copy()
    moved[index, 0] += 1.0
    with pytest.raises(ValueError, match="fixed"):
        wall.set_state(positions=moved)


def test_scene_errors_name_the_json_path(scenes, tmp_path):
    with pytest.raises(tumble.SceneError, match=r"bodies\[0\]\.mass"):
        tumble.Simulation.from_file(os.path.join(scenes, "tumbling_box.json"),
                                    overrides={"bodies[0].mass": -1})
    scene = load_json(os.path.join(scenes, "double_pendulum.json"))
    scene["solver"] = {"tolerence": 1e-9}
    with pytest.raises(tumble.SceneError, match=r"solver\.tolerence.*tolerance"):
        tumble.Simulation.from_dict(scene, name="mine")
    with pytest.raises(tumble.SceneError, match="expected a dict"):
        tumble.Simulation.from_dict([1, 2])
    with pytest.raises(tumble.SceneError, match="cannot read"):
        tumble.Simulation.from_file(str(tmp_path / "missing.json"))
    assert issubclass(tumble.SceneError, ValueError)


def test_step_stops_at_a_failed_step_under_stop(scenes):
    # A pendulum: the tumbling box (free, no gravity) is solved at its inertial prediction, where
    # Newton starts, so one iteration converges there.
    sim = tumble.Simulation.from_file(os.path.join(scenes, "pendulum.json"),
                                      overrides={"solver.max_iterations": 1})
    report = sim.step(50)
    assert not report.converged and report.failure == "newton"
    assert report.newton_stop == "iteration_limit" and "max_iterations" in report.message
    assert sim.step_index == 1


def test_step_report_counts_split_steps(scenes):
    # tests/data/cli/split_steps.json converges only as two steps of h/2 (solver.max_step_splits).
    path = os.path.join(os.path.dirname(scenes), "tests", "data", "cli", "split_steps.json")
    split = tumble.Simulation.from_file(path)
    report = split.step()
    assert report.converged and report.step_splits == 1 and split.time == 0.01
    unsplit = tumble.Simulation.from_file(path, overrides={"solver.max_step_splits": 0})
    report = unsplit.step()
    assert not report.converged and report.step_splits == 0


def test_step_report_counts_euler_fallbacks(scenes):
    # The pendulum under the trapezoidal rule at h = 0.02: at step 16 the explicit half step has no
    # solution, and the step is made again by implicit Euler; without splits it fails.
    path = os.path.join(scenes, "pendulum.json")
    overrides = {"integrator": "trapezoidal", "time_step": 0.02}
    sim = tumble.Simulation.from_file(path, overrides=overrides)
    reports = [sim.step() for _ in range(20)]
    assert all(r.converged for r in reports)
    assert sum(r.euler_fallbacks for r in reports) >= 1
    strict = tumble.Simulation.from_file(path, overrides={**overrides, "solver.max_step_splits": 0})
    reports = [strict.step() for _ in range(20)]
    assert not all(r.converged for r in reports)
    assert sum(r.euler_fallbacks for r in reports) == 0


def test_step_report_counts_restitution_impacts():
    # A ball of restitution 0.5 dropped 0.5 m: the landing step reports its impact, and the ball
    # leaves at half its impact speed sqrt(2 g 0.5).
    scene = {"time_step": 1 / 240, "steps": 200, "ground": {},
             "materials": {"bouncy": {"restitution": 0.5}},
             "bodies": [{"name": "ball", "shape": {"type": "sphere", "radius": 0.1},
                         "material": "bouncy", "position": [0, 0, 0.6]}]}
    sim = tumble.Simulation.from_dict(scene)
    impacts = 0
    while impacts == 0 and sim.step_index < 200:
        impacts = sim.step().restitution_impacts
    assert impacts == 1
    assert abs(sim.velocities[0, 2] - 0.5 * (2 * 9.81 * 0.5) ** 0.5) < 1e-3


STAGES = {"collision", "assembly", "analysis", "factorization", "solve", "gap_limit",
          "line_search", "restitution"}


def test_step_report_and_run_split_the_time_by_stage(tmp_path):
    # A box dropped onto a rough ground: the stages of run.json's totals.stage_seconds, per step
    # and per run; the parts are within the step's own timer, the steps within the run's wall.
    scene = {"time_step": 1 / 60, "steps": 30, "ground": {"material": "rough"},
             "materials": {"rough": {"friction": 0.5}},
             "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.2, 0.2, 0.2]},
                         "material": "rough", "position": [0, 0, 0.12]}]}
    sim = tumble.Simulation.from_dict(scene)
    total = dict.fromkeys(STAGES | {"step"}, 0.0)
    for _ in range(15):
        report = sim.step()
        seconds = report.stage_seconds
        assert set(seconds) == STAGES | {"step"}
        assert all(v >= 0.0 for v in seconds.values())
        assert sum(seconds[k] for k in STAGES) <= seconds["step"]
        for k in total:
            total[k] += seconds[k]
    assert total["collision"] > 0.0 and total["assembly"] > 0.0 and total["factorization"] > 0.0
    summary = sim.run(str(tmp_path / "run"), steps=15)
    run_seconds = summary["stage_seconds"]
    assert set(run_seconds) == STAGES | {"step"}
    assert sum(run_seconds[k] for k in STAGES) <= run_seconds["step"] <= summary["wall_seconds"]
    assert load_json(tmp_path / "run" / "run.json")["totals"]["stage_seconds"] == run_seconds


def test_step_report_says_when_a_landing_restarted_the_friction_solve():
    # A box dropped 2 cm onto a rough ground: the step in which it lands started with no contact,
    # so its second solve (friction lagged at the landing) starts again at the first iterate;
    # no step before or after does.
    scene = {"time_step": 1 / 60, "steps": 30, "ground": {"material": "rough"},
             "materials": {"rough": {"friction": 0.5}},
             "bodies": [{"name": "box", "shape": {"type": "box", "size": [0.2, 0.2, 0.2]},
                         "material": "rough", "position": [0, 0, 0.12],
                         "velocity": [0.3, 0, 0]}]}
    sim = tumble.Simulation.from_dict(scene)
    restarts = []
    for _ in range(30):
        report = sim.step()
        assert report.converged
        if report.landing_restart:
            restarts.append(sim.step_index)
    assert len(restarts) == 1
    landed = restarts[0]
    assert 2 <= landed <= 5  # 2 cm of free fall take 0.064 s: the fourth step of 1/60
    assert sim.energy()["contacts"] > 0


def test_ctrl_c_interrupts_step_and_run(scenes, tmp_path):
    path = os.path.join(scenes, "tumbling_box.json")
    previous = signal.signal(signal.SIGALRM, signal.default_int_handler)  # raises KeyboardInterrupt
    try:
        sim = tumble.Simulation.from_file(path)
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(KeyboardInterrupt):
            sim.step(10**8)
        assert 0 < sim.step_index < 10**8
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        with pytest.raises(KeyboardInterrupt):
            sim.run(str(tmp_path), steps=10**8)
        run = load_json(tmp_path / "run.json")
        assert run["status"] == "interrupted"
        rows = read_csv(tmp_path / "energy.csv")
        assert int(rows[-1]["step"]) == sim.step_index
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_the_gil_is_released_while_stepping(random_scene):
    sim = tumble.Simulation.from_file(random_scene("pile", "--bodies", "8", "--seed", "2"))
    worker = threading.Thread(target=sim.step, args=(40,))
    ticks = 0
    worker.start()
    while worker.is_alive():
        ticks += 1  # runs only while the worker does not hold the GIL
    worker.join()
    assert sim.step_index == 40
    assert ticks > 1000


def test_save_and_load_state_continue_bitwise(random_scene):
    scene = random_scene("articulation", "--links", "6", "--seed", "4", "--integrator",
                         "trapezoidal", "--duration", "0.3")
    a = tumble.Simulation.from_file(scene)
    a.step(10)
    saved = a.save_state()
    assert isinstance(saved, bytes)
    a.step(15)
    b = tumble.Simulation.from_file(scene)
    b.load_state(saved)
    assert b.step_index == 10
    b.step(15)
    assert np.array_equal(state_rows(a), state_rows(b))
    with pytest.raises(ValueError, match="load_state"):
        b.load_state(saved[:-3])
    other = tumble.Simulation.from_file(random_scene("pile", "--bodies", "3", "--seed", "1"))
    with pytest.raises(ValueError, match="bodies"):
        other.load_state(saved)
