"""chimera::Error arrives as chimera.Error (a ValueError) with the C++ message, and the world is
unchanged after a refused call."""
import math

import numpy as np
import pytest

import chimera


def test_error_is_a_value_error():
    assert issubclass(chimera.Error, ValueError)


def test_bad_body_definition_names_field_and_value_and_changes_nothing():
    world = chimera.HybridWorld()
    world.add_static_plane([0, 1, 0], 0.0)
    good = chimera.BodyDef()
    good.pose = chimera.Pose([0, 1, 0])
    world.create_body(good)
    before = world.state_hash(), world.body_count(), world.structure_version
    bad = chimera.BodyDef()
    bad.mass = -1.0
    with pytest.raises(chimera.Error, match=r"BodyDef\.mass = -1 must be finite and > 0"):
        world.create_body(bad)
    bad.mass = math.nan
    with pytest.raises(chimera.Error, match=r"BodyDef\.mass"):
        world.create_body(bad)
    bad = chimera.BodyDef()
    bad.linear_velocity = [math.inf, 0, 0]
    with pytest.raises(chimera.Error, match=r"BodyDef\.linearVelocity"):
        world.create_body(bad)
    assert (world.state_hash(), world.body_count(), world.structure_version) == before


def test_stale_and_unset_ids_are_refused():
    world = chimera.HybridWorld()
    body = world.create_body(chimera.BodyDef())
    world.destroy_body(body)
    for call in (lambda: world.center_of_mass(body), lambda: world.destroy_body(body),
                 lambda: world.particle_positions(body),
                 lambda: world.request_switch(chimera.BodyId(), chimera.Representation.Rigid)):
        with pytest.raises(chimera.Error, match="BodyId"):
            call()


def test_settings_scenes_and_particle_world_errors():
    s = chimera.HybridSettings()
    s.fixed_dt = -0.01
    with pytest.raises(chimera.Error, match="fixedDt"):
        chimera.HybridWorld(s)
    with pytest.raises(chimera.Error, match="drop"):  # lists the bundled scenes
        chimera.load_scene("no_such_scene")
    with pytest.raises(chimera.Error, match="<test>"):
        chimera.parse_scene("{ not json", "<test>")
    pw = chimera.ParticleWorld()
    g = chimera.GroupDef()
    g.particles = [chimera.ParticleDef([0, 1, 0], radius=-0.1)]
    with pytest.raises(chimera.Error, match="radius"):
        pw.add_group(g)
    assert pw.groups() == [] and pw.structure_version == 0
    with pytest.raises(chimera.Error, match="dt"):
        pw.step(math.nan)
    with pytest.raises(chimera.Error, match="orientation"):
        chimera.Pose([0, 0, 0], [1, 0, 0])  # three numbers, not four
    with pytest.raises(chimera.Error, match="frameCount"):
        chimera.compare("drop", 0.1, frame_count=1)
