"""The step report reaches Python whole: fracture and switch events with their momenta, and the
energy ledger whose stage entries add up to the step's change."""
import numpy as np

import chimera


def test_wall_fractures_conserve_momentum_and_the_ledger_adds_up():
    # The wall's hybrid run: the ball turns bricks into particles on impact, they break into
    # rigid fragments and, below 8 particles, debris (README: the wall table).
    sw = chimera.SceneWorld(chimera.load_scene("wall"), chimera.Mode.Hybrid)
    world = sw.world
    fractures, switches = [], []
    for _ in range(120):
        sw.step()
        r = world.last_report()
        fractures += r.fractures
        switches += r.switches
        e = r.energy
        # Stages add up to the step's change (doubles of ~1000 J: 1e-9 relative).
        stages = e.commands + e.rigid_step + e.particle_step + e.write_back
        assert abs((e.end - e.start) - stages) <= 1e-9 * abs(e.end) + 1e-9
        assert r.profile.total >= 0.0 and r.live_particles == sw.measure().particles
    assert switches and fractures
    for s in switches:
        rep = s.report
        # Measured: switches 1.7e-8 relative, fractures 1.2e-7 (float32 particle sums of the
        # bridge's exact conversions); 1e-5 leaves room for other scenes, catches a lost body.
        scale = max(np.linalg.norm(rep.linear_momentum_before), 1e-6)
        assert np.linalg.norm(rep.linear_momentum_after - rep.linear_momentum_before) <= 1e-5 * scale
    for f in fractures:
        assert not world.contains(f.parent)
        assert len(f.fragments) + f.debris_pieces >= 2  # rigid fragments and debris pieces
        for frag in f.fragments:
            assert world.contains(frag) or any(frag == g.parent for g in fractures)
        scale = max(np.linalg.norm(f.linear_momentum_before), 1e-6)
        assert np.linalg.norm(f.linear_momentum_after - f.linear_momentum_before) <= 1e-5 * scale
        assert f.linear_momentum_before.dtype == np.float64


def test_debris_and_the_fracture_budget_reach_the_report():
    # Three bricks spinning at 15 rad/s, pre-fractured by a corner seed and a centre seed: the
    # corner tears off (links across pieces hold 1 N) as a debris piece of 7 particles (under
    # min_fragment_particles 12), and at most one fracture per step is applied, so they fracture
    # in three consecutive steps (tests/hybrid/test_debris.cpp holds the same in C++).
    settings = chimera.HybridSettings()
    settings.max_fractures_per_step = 1
    world = chimera.HybridWorld(settings)
    for i in range(3):
        d = chimera.BodyDef()
        d.shape = chimera.ShapeDesc.box([0.3, 0.15, 0.15])
        d.mass = 3.0
        d.pose = chimera.Pose([3.0 * i, 10.0, 0.0])
        d.representation = chimera.Representation.Particles
        d.angular_velocity = [0.0, 0.0, 15.0]
        c = d.cluster
        c.model = chimera.ClusterModel.DistanceNetwork
        c.breakable = True
        c.break_force = 1000.0
        pf = chimera.PreFracture()
        pf.seeds = [[0.3, 0.15, 0.15], [0.0, 0.0, 0.0]]
        pf.weakening = 1e-3
        c.pre_fracture = pf
        c.min_fragment_particles = 12
        c.small_fragments = chimera.SmallFragments.Debris
        c.debris_lifetime = 0.5
        d.cluster = c
        d.policies.fracture.enabled = True
        world.create_body(d)
    steps, deferred, removed = [], [], 0
    for s in range(60):
        r = world.step()
        for f in r.fractures:
            steps.append(s)
            assert len(f.fragments) == 1 and f.debris_pieces == 1 and f.debris_particles == 7
            p0, p1 = f.linear_momentum_before, f.linear_momentum_after
            assert np.linalg.norm(p1 - p0) <= 1e-5 * np.linalg.norm(p0)  # float state, as in C++
        if r.fractures:
            deferred.append(r.deferred_fractures)
        removed += r.debris.removed_pieces
    assert steps == [steps[0], steps[0] + 1, steps[0] + 2]
    assert deferred == [2, 1, 0]
    assert removed == 3 and r.debris.live_pieces == 0
