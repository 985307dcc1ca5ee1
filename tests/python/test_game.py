"""The game-facing API from Python, checked as physics against the same figures the C++ tests
use: spatial queries hit at analytic points in both representations, contact events carry a
resting box's weight, sensors report without pushing, a hinge keeps its anchor across
switches, kinematic bodies land on their targets, and filters and ignore lists stop contacts."""
import math

import numpy as np
import pytest

import chimera

G = 9.81
DT = 1.0 / 60.0


def box(half, mass, at, rep=chimera.Representation.Rigid):
    d = chimera.BodyDef()
    d.shape = chimera.ShapeDesc.box(half)
    d.mass = mass
    d.pose = chimera.Pose(at)
    d.representation = rep
    return d


def test_a_ray_hits_a_box_on_its_face_in_both_representations():
    # A ray down onto a 0.4 m cube resting on the ground: rigid, it hits the top face at
    # y = 0.4 exactly (Bullet's ray test, float rounding 1e-5); as particles, the sphere of a
    # particle near the face, within one particle radius (5 cm) of it (the C++ test measured
    # 0.77 r on a flat face).
    for rep, tol in [(chimera.Representation.Rigid, 1e-4), (chimera.Representation.Particles, 0.05)]:
        world = chimera.HybridWorld()
        world.add_static_plane([0, 1, 0], 0.0)
        body = world.create_body(box([0.2, 0.2, 0.2], 1.0, [0.0, 0.2, 0.0], rep))
        hit = world.ray_cast([0.01, 2.0, 0.02], [0.0, -4.0, 0.0])
        assert hit is not None
        assert hit.target.body == body
        assert hit.target.representation == rep
        assert abs(hit.point[1] - 0.4) < tol
        assert hit.normal[1] > 0.7
        assert abs(hit.fraction - (2.0 - hit.point[1]) / 4.0) < 1e-5
        # Filters: without bodies the ray reaches the ground plane at y = 0.
        f = chimera.QueryFilter()
        f.bodies = False
        ground = world.ray_cast([0.01, 2.0, 0.02], [0.0, -4.0, 0.0], f)
        assert ground is not None and ground.target.static_geometry.is_set()
        assert abs(ground.point[1]) < 1e-4
        # A Python callback can refuse candidates.
        f = chimera.QueryFilter()
        f.accept = lambda target: target.body != body
        assert world.ray_cast([0.01, 2.0, 0.02], [0.0, -4.0, 0.0], f).target.static_geometry.is_set()
        assert [t.body for t in world.overlap(chimera.ShapeDesc.sphere(0.1), chimera.Pose([0, 0.3, 0]))] == [body]


def test_contact_events_carry_a_resting_boxs_weight():
    # A 2 kg box settled on the ground: a Persist event per step whose normal impulse is
    # m g dt = 0.327 N s within 1 % (the C++ test bounds it at 1e-3; 1 % leaves room for the
    # particle lattice's jitter at rest), as rigid and as particles.
    for rep in [chimera.Representation.Rigid, chimera.Representation.Particles]:
        world = chimera.HybridWorld()
        ground = world.add_static_plane([0, 1, 0], 0.0)
        body = world.create_body(box([0.2, 0.2, 0.2], 2.0, [0.0, 0.2, 0.0], rep))
        phases = []
        for _ in range(90):
            report = world.step()
            mine = [e for e in report.contacts if e.a == body and e.static_id == ground]
            assert len(mine) <= 1
            phases += [e.phase for e in mine]
        assert phases[0] == chimera.ContactPhase.Begin
        assert phases.count(chimera.ContactPhase.Begin) == 1
        assert mine[0].phase == chimera.ContactPhase.Persist
        assert abs(mine[0].normal_impulse - 2.0 * G * DT) < 0.01 * 2.0 * G * DT
        assert mine[0].normal[1] > 0.99


def test_a_sensor_reports_a_falling_body_and_does_not_slow_it():
    world = chimera.HybridWorld()
    sensor = world.add_static_box([1, 0.2, 1], chimera.Pose([0, 2, 0]), sensor=True)
    body = world.create_body(box([0.1, 0.1, 0.1], 1.0, [0.0, 4.0, 0.0]))
    twin_world = chimera.HybridWorld()
    twin = twin_world.create_body(box([0.1, 0.1, 0.1], 1.0, [0.0, 4.0, 0.0]))
    seen = set()
    for _ in range(60):
        for e in world.step().contacts:
            if e.static_id == sensor:
                assert e.sensor and e.normal_impulse == 0.0
                seen.add(e.phase)
        twin_world.step()
    assert chimera.ContactPhase.Begin in seen and chimera.ContactPhase.End in seen
    # Bit for bit the motion of the same body without the sensor.
    assert np.array_equal(world.center_of_mass(body), twin_world.center_of_mass(twin))


def test_a_hinge_keeps_its_anchor_while_the_door_switches():
    # A 5 kg door on a vertical hinge at its edge, spinning at 1 rad/s, switched every 15 steps:
    # the two anchors stay within 5 mm (the C++ test's bound; Bullet's hinge under the door's
    # weight measured 3 mm).
    world = chimera.HybridWorld()
    d = box([0.4, 0.5, 0.05], 5.0, [0.42, 1.0, 0.0])
    d.angular_velocity = [0.0, 1.0, 0.0]
    door = world.create_body(d)
    j = chimera.JointDef()
    j.kind = chimera.JointKind.Hinge
    j.body_a = door
    j.anchor_a = [-0.42, 0.0, 0.0]
    j.anchor_b = [0.0, 1.0, 0.0]
    j.axis = [0.0, 1.0, 0.0]
    joint = world.add_joint(j)
    assert world.joints() == [joint]
    worst = 0.0
    for s in range(120):
        if s % 15 == 14:
            rep = world.representation(door)
            world.request_switch(door, chimera.Representation.Particles
                                 if rep == chimera.Representation.Rigid
                                 else chimera.Representation.Rigid)
        world.step()
        st = world.joint_state(joint)
        worst = max(worst, float(np.linalg.norm(st.anchor_a - st.anchor_b)))
    assert worst < 0.005
    bad = chimera.JointDef()
    bad.kind = chimera.JointKind.Hinge
    bad.body_a = door
    bad.axis = [0.0, 0.0, 0.0]
    with pytest.raises(chimera.Error, match="axis"):
        world.add_joint(bad)
    world.remove_joint(joint)
    assert not world.contains_joint(joint)


def test_kinematic_bodies_land_on_their_targets_and_filters_stop_contacts():
    world = chimera.HybridWorld()
    world.add_static_plane([0, 1, 0], 0.0)
    d = box([0.5, 0.05, 0.5], 10.0, [0.0, 0.5, 0.0])
    d.motion = chimera.Motion.Kinematic
    paddle = world.create_body(d)
    for s in range(1, 31):
        target = chimera.Pose([0.02 * s, 0.5, 0.0])
        world.set_kinematic_target(paddle, target)
        world.step()
        assert np.allclose(world.center_of_mass(paddle), target.position, atol=1e-6)
    with pytest.raises(chimera.Error):
        world.request_switch(paddle, chimera.Representation.Particles)
    # A box whose mask leaves out the ground's layer falls through it; an ignored pair too.
    ghost = box([0.1, 0.1, 0.1], 1.0, [3.0, 0.3, 0.0])
    ghost.filter = chimera.CollisionFilter(layer=2, mask=0xFFFFFFFE)  # not the ground's layer 1
    ghost_id = world.create_body(ghost)
    a = world.create_body(box([0.1, 0.1, 0.1], 1.0, [5.0, 0.1, 0.0]))
    b = world.create_body(box([0.1, 0.1, 0.1], 1.0, [5.0, 0.5, 0.0]))
    world.ignore_collision(a, b)
    assert world.collision_ignored(a, b)
    for _ in range(30):
        world.step()
    assert world.center_of_mass(ghost_id)[1] < 0.0  # fell through the ground it ignores
    assert world.center_of_mass(b)[1] < 0.25        # sank into a, which it ignores
