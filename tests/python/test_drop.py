"""A drop in both representations from Python gives the C++ figures: free flight against the
analytic parabola (each representation's integrator), and the drop scene stepped from Python
equals, step for step, the C++ comparison runner's timeline.csv written by chimera-demo."""
import csv
import os
import subprocess

import numpy as np

import chimera

G = 9.81
DT = 1.0 / 60.0


def dropped_box(representation):
    world = chimera.HybridWorld()
    d = chimera.BodyDef()
    d.shape = chimera.ShapeDesc.box([0.2, 0.2, 0.2])
    d.mass = 2.0
    d.pose = chimera.Pose([0.0, 10.0, 0.0])
    d.representation = representation
    return world, world.create_body(d)


def test_free_flight_follows_each_representations_integrator():
    # 30 steps (0.5 s) in the air, no ground. Particles: the predictor is exact for constant
    # acceleration, so y = y0 - g t^2 / 2. Rigid: Bullet's semi-implicit Euler, whose position
    # after n steps is y0 - g dt^2 n (n + 1) / 2 (its stored velocity lags by g dt / 2). The
    # tolerance, 2e-5 m, is a few float32 ulps at 10 m (ulp 9.5e-7) accumulated over 30 steps.
    n = 30
    for rep, expected in [
        (chimera.Representation.Particles, 10.0 - 0.5 * G * (n * DT) ** 2),
        (chimera.Representation.Rigid, 10.0 - G * DT * DT * n * (n + 1) / 2),
    ]:
        world, body = dropped_box(rep)
        for _ in range(n):
            report = world.step()
            assert report.switches == [] and report.quarantined == []
        c = world.center_of_mass(body)
        assert c.dtype == np.float32 and c.shape == (3,)
        assert abs(float(c[1]) - expected) < 2e-5, (rep, c, expected)
        assert abs(float(c[0])) < 1e-6 and abs(float(c[2])) < 1e-6
        # Momentum is M v with v = -g t (particles) or Bullet's -g n dt (rigid): exact to float.
        p = world.linear_momentum(body)
        assert abs(float(p[1]) + 2.0 * G * n * DT) < 1e-4 * 2.0 * G * n * DT
        # The two representations differ by exactly the integrators' offset g dt t / 2.
    a, ida = dropped_box(chimera.Representation.Particles)
    b, idb = dropped_box(chimera.Representation.Rigid)
    for _ in range(n):
        a.step()
        b.step()
    offset = float(a.center_of_mass(ida)[1] - b.center_of_mass(idb)[1])
    assert abs(offset - 0.5 * G * DT * n * DT) < 2e-5


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    runs = {}
    for r in rows:
        runs.setdefault(r["run"], []).append(r)
    return runs


def test_drop_scene_stepped_from_python_equals_the_cpp_runner(demo_exe, tmp_path):
    # The C++ runner, as a user runs it: 1.5 s of the drop (the hybrid run switches to particles
    # on landing), timeline.csv printed with %.9g for energies and momenta.
    out = tmp_path / "drop"
    subprocess.run([demo_exe, "compare", "--scene", "drop", "--seconds", "1.5", "--no-render",
                    "--out", str(out)], check=True, capture_output=True)
    runs = read_csv(out / "timeline.csv")
    assert set(runs) == {"rigid", "particles", "hybrid"}
    scene = chimera.load_scene("drop")
    for mode in (chimera.Mode.Rigid, chimera.Mode.Particles, chimera.Mode.Hybrid):
        name = mode.name.lower()
        world = chimera.SceneWorld(scene, mode)
        switches = 0
        for row in runs[name]:
            world.step()
            switches += len(world.world.last_report().switches)
            m = world.measure()
            # Same program, same inputs: bit-identical, so the only difference is the CSV's
            # 9 significant digits (relative 5e-9; 1e-9 J absolute for values near zero).
            for column, value in [("kinetic", m.kinetic), ("potential", m.potential),
                                  ("energy", m.energy()), ("px", m.momentum[0]),
                                  ("py", m.momentum[1]), ("pz", m.momentum[2]),
                                  ("particles", m.particles)]:
                assert abs(float(row[column]) - value) <= 5e-9 * abs(value) + 1e-9, (
                    name, row["step"], column, row[column], value)
        assert int(runs[name][-1]["step"]) == world.world.step_count
        if mode == chimera.Mode.Hybrid:
            assert switches >= 1  # the impact policy fired: both representations were used
        else:
            assert switches == 0
    # And the Python comparison runner is the same run.
    c = chimera.compare("drop", 1.5)
    for name, rows in runs.items():
        energy = np.array([float(r["energy"]) for r in rows])
        np.testing.assert_allclose(c.timeline[name]["energy"], energy, rtol=5e-9, atol=1e-9)
