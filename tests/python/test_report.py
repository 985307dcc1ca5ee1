"""The step report reaches Python whole: fracture and switch events with their momenta, and the
energy ledger whose stage entries add up to the step's change."""
import numpy as np

import chimera


def test_wall_fractures_conserve_momentum_and_the_ledger_adds_up():
    # The wall's hybrid run: the ball turns bricks into particles on impact, they break into
    # rigid fragments (README: 7 switches, 6 fractures in 3 s).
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
        assert len(f.fragments) >= 2
        for frag in f.fragments:
            assert world.contains(frag) or any(frag == g.parent for g in fractures)
        scale = max(np.linalg.norm(f.linear_momentum_before), 1e-6)
        assert np.linalg.norm(f.linear_momentum_after - f.linear_momentum_before) <= 1e-5 * scale
        assert f.linear_momentum_before.dtype == np.float64
