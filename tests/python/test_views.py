"""Particle views read the world's storage in place and raise chimera.Error, never crash,
once a structural change (switch, fracture, creation, destruction) may have moved it."""
import threading

import numpy as np
import pytest

import chimera


def particle_box(world, y=2.0):
    d = chimera.BodyDef()
    d.shape = chimera.ShapeDesc.box([0.25, 0.25, 0.25])
    d.pose = chimera.Pose([0.0, y, 0.0])
    d.representation = chimera.Representation.Particles
    return world.create_body(d)


def test_view_reads_live_positions_until_a_switch_then_raises():
    world = chimera.HybridWorld()
    world.add_static_plane([0, 1, 0], 0.0)
    body = particle_box(world)
    view = world.particle_positions(body)
    masses = np.array(world.cluster_template(body).masses, dtype=np.float64)
    assert view.shape == (len(masses), 3) and len(view) == len(masses) and view.valid
    before = np.asarray(view)
    for _ in range(5):
        world.step()
    # The same view shows the new positions (it reads the world's storage, copies nothing):
    # their mass-weighted mean is the body's centre of mass. 1e-5 m: float32 sums of ~100
    # positions near 2 m (ulp 2.4e-7) against the world's own float32 sum.
    x = np.asarray(view, dtype=np.float64)
    assert not np.array_equal(x, before)
    com = (masses[:, None] * x).sum(axis=0) / masses.sum()
    np.testing.assert_allclose(com, world.center_of_mass(body), atol=1e-5)
    assert view[0].shape == (3,) and view[:, 1].shape == (len(masses),)
    assert view[:2].flags.owndata and isinstance(view[0, 1], np.float32)  # no alias escapes
    assert world.particle_group(body).is_set()
    # Handed-out arrays are copies: writing to one leaves the world alone.
    copy = view.copy()
    copy[:] = 0.0
    assert np.asarray(view)[0, 1] != 0.0

    world.request_switch(body, chimera.Representation.Rigid)
    assert view.valid  # queued only: the storage has not moved yet
    report = world.step()
    assert [e.body for e in report.switches] == [body]
    assert not view.valid
    for access in (lambda: view[0], lambda: len(view), lambda: view.shape,
                   lambda: np.asarray(view), view.copy):
        with pytest.raises(chimera.Error, match="stale"):
            access()
    assert copy.shape == (len(masses), 3)  # copies stay usable
    assert not world.particle_group(body).is_set()
    # A new view of the (now rigid) body is empty.
    assert world.particle_positions(body).shape == (0, 3)


def test_views_turn_stale_on_creation_destruction_and_ropes():
    world = chimera.HybridWorld()
    a = particle_box(world)
    view = world.particle_positions(a)
    particle_box(world, y=4.0)  # may reallocate the particle storage
    with pytest.raises(chimera.Error, match="stale"):
        view[0]
    rope = chimera.RopeDef()
    rope.points = np.array([[2.0, 3.0 - 0.1 * i, 0.0] for i in range(8)], dtype=np.float32)
    r = world.create_rope(rope)
    rope_view = world.rope_positions(r)
    np.testing.assert_allclose(np.asarray(rope_view), rope.points)
    world.destroy_rope(r)
    with pytest.raises(chimera.Error, match="stale"):
        np.asarray(rope_view)
    with pytest.raises(chimera.Error, match="RopeId"):
        world.rope_positions(r)


def test_view_keeps_its_world_alive():
    def make():
        world = chimera.HybridWorld()
        return world.particle_positions(particle_box(world))

    view = make()  # the world object is gone from Python's namespace, not from memory
    assert view.shape[1] == 3 and np.isfinite(np.asarray(view)).all()


def test_particle_world_views_and_solver():
    pw = chimera.ParticleWorld()
    g = chimera.GroupDef()
    g.particles = [chimera.ParticleDef([0.1 * i, 5.0, 0.0]) for i in range(4)]
    g.distances = [chimera.DistanceDef(i, i + 1) for i in range(3)]
    group = pw.add_group(g)
    x = pw.positions(group)
    v = pw.velocities(group)
    for _ in range(60):
        pw.step(1.0 / 60.0)
    # One second of free fall with the exact predictor: v = -g t, y = y0 - g t^2 / 2
    # (1e-4: float32 accumulation over 600 sub-steps at 5 m).
    np.testing.assert_allclose(np.asarray(v)[:, 1], -9.81, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(x)[:, 1], 5.0 - 0.5 * 9.81, atol=1e-4)
    pw.add_group(g)
    with pytest.raises(chimera.Error, match="stale"):
        x[0]


def test_step_releases_the_gil_and_guards_the_world():
    # While one thread steps (GIL released), this thread runs; a call into the stepping world
    # from here raises chimera.Error instead of racing. If step held the GIL this thread could
    # not run during a step and the call would never be refused.
    scene = chimera.load_scene("wall")
    sw = chimera.SceneWorld(scene, chimera.Mode.Particles)  # ~20 ms per step
    world = sw.world
    done = threading.Event()

    def run():
        for _ in range(20):
            sw.step()
        done.set()

    t = threading.Thread(target=run)
    t.start()
    refused = 0
    while not done.is_set():
        try:
            world.body_count()
        except chimera.Error as e:
            assert "another thread" in str(e)
            refused += 1
    t.join()
    assert refused > 0
    assert world.step_count == 20  # every step ran, none was disturbed
