"""Snapshots from Python: save_snapshot() gives bytes, restore_snapshot(bytes) gives the same
world back (ids, representations, the state hash, and then the same motion bit for bit), and
corrupt bytes are refused with chimera.Error, the world unchanged."""
import pytest

import chimera


def scene():
    world = chimera.HybridWorld()
    world.add_static_plane([0, 1, 0], 0.0)
    d = chimera.BodyDef()
    d.shape = chimera.ShapeDesc.box([0.2, 0.2, 0.2])
    d.pose = chimera.Pose([0.0, 0.2, 0.0])
    box = world.create_body(d)
    d.pose = chimera.Pose([0.0, 0.9, 0.0])
    d.representation = chimera.Representation.Particles
    cluster = world.create_body(d)
    for _ in range(10):
        world.step()
    world.request_switch(box, chimera.Representation.Particles)
    return world, box, cluster


def test_a_restored_world_is_the_saved_one_and_moves_alike():
    world, box, cluster = scene()
    snap = world.save_snapshot()
    assert isinstance(snap, bytes) and snap[:8] == b"CHIMSNAP"
    restored = chimera.HybridWorld()
    restored.restore_snapshot(snap)
    assert restored.bodies() == world.bodies()
    assert restored.representation(cluster) == chimera.Representation.Particles
    assert restored.switch_pending(box)
    assert restored.state_hash() == world.state_hash()
    assert restored.save_snapshot() == snap
    # Two worlds restored from one snapshot stay bit-identical (the queued switch included).
    twin = chimera.HybridWorld()
    twin.restore_snapshot(snap)
    for _ in range(30):
        restored.step()
        twin.step()
        assert restored.state_hash() == twin.state_hash()
    assert restored.representation(box) == chimera.Representation.Particles


def test_corrupt_and_truncated_snapshots_are_refused_world_unchanged():
    world, _, _ = scene()
    snap = world.save_snapshot()
    target, _, _ = scene()
    target.step()
    before = (target.state_hash(), target.save_snapshot())
    flipped = bytearray(snap)
    flipped[len(snap) // 2] ^= 0x10
    for bad in (snap[: len(snap) // 3], bytes(flipped), b"", b"CHIMSNAP"):
        with pytest.raises(chimera.Error):
            target.restore_snapshot(bytes(bad))
        assert (target.state_hash(), target.save_snapshot()) == before
    with pytest.raises(chimera.Error, match="checksum"):
        target.restore_snapshot(bytes(flipped))
