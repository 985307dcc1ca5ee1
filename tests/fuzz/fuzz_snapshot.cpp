// fuzzSnapshot (fuzz_entries.h): HybridWorld::restoreSnapshot must refuse any bytes that are
// not a valid snapshot with chimera::Error, leaving the world exactly as it was, and a snapshot
// it accepts must run and save back to itself.
#include "fuzz_entries.h"

#include "api_driver.h"

#include <chimera/hybrid/hybrid.h>

#include <cmath>
#include <string>
#include <vector>

namespace chimera::fuzz {

namespace {

// The format's CRC-32 (hybrid/README.md, "Snapshots"): the last four bytes, little-endian,
// over every byte before them.
std::uint32_t crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

// The world the bytes are restored into: a ground, a box and a rope (something to keep).
void buildTarget(HybridWorld& w) {
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  BodyDef d;
  d.shape = bridge::ShapeDesc::box(Vec3::Constant(0.2f));
  d.pose.position = Vec3(0.0f, 0.2f, 0.0f);
  w.createBody(d);
  RopeDef r;
  r.points = {Vec3(1, 1, 0), Vec3(1.1f, 1, 0)};
  w.createRope(r);
  w.step();
}

}  // namespace

std::vector<std::uint8_t> snapshotSeed() {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  w.addStaticBox(Vec3(0.3f, 0.1f, 0.3f), Pose{Vec3(2.0f, 0.5f, 0.0f), Quat::Identity()});
  BodyDef box;
  box.shape = bridge::ShapeDesc::box(Vec3::Constant(0.15f));
  box.pose.position = Vec3(0.0f, 0.15f, 0.0f);
  const BodyId a = w.createBody(box);
  BodyDef c = box;
  c.pose.position = Vec3(0.0f, 0.7f, 0.0f);
  c.representation = Representation::Particles;
  c.cluster.particleRadius = 0.075f;
  const BodyId b = w.createBody(c);
  const BodyId gone = w.createBody(box);
  w.destroyBody(gone);
  RopeDef r;
  r.points = {Vec3(2, 0.7f, 0), Vec3(2.1f, 0.7f, 0), Vec3(2.2f, 0.7f, 0)};
  r.startBody = a;
  w.createRope(r);
  JointDef j;
  j.bodyA = a;
  j.bodyB = b;
  j.anchorA = Vec3(0, 0.3f, 0);
  j.anchorB = Vec3(0, -0.25f, 0);
  w.addJoint(j);
  w.ignoreCollision(a, b);
  for (int i = 0; i < 5; ++i) w.step();
  w.requestSwitch(b, Representation::Rigid);
  std::vector<std::uint8_t> input{1};  // flags: reseal the checksum
  const std::vector<std::uint8_t> s = w.saveSnapshot();
  input.insert(input.end(), s.begin(), s.end());
  return input;
}

void fuzzSnapshot(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return;
  // The first byte's bit 0 reseals the checksum, so mutations reach the parser behind it.
  std::vector<std::uint8_t> bytes(data + 1, data + size);
  if ((data[0] & 1u) && bytes.size() >= 4) {
    const std::uint32_t c = crc32(bytes.data(), bytes.size() - 4);
    for (int i = 0; i < 4; ++i)
      bytes[bytes.size() - 4 + std::size_t(i)] = std::uint8_t(c >> (8 * i));
  }
  HybridWorld w;
  buildTarget(w);
  const std::uint64_t hash = w.stateHash();
  const std::vector<std::uint8_t> before = w.saveSnapshot();
  try {
    w.restoreSnapshot(bytes);
  } catch (const Error&) {
    if (w.stateHash() != hash || w.saveSnapshot() != before)
      throw PropertyViolation("a refused snapshot changed the world");
    return;
  }
  // Accepted: it saves to bytes a second world restores to the same bytes, and it steps.
  const std::vector<std::uint8_t> saved = w.saveSnapshot();
  HybridWorld again;
  again.restoreSnapshot(saved);
  if (again.saveSnapshot() != saved || again.stateHash() != w.stateHash())
    throw PropertyViolation("a restored snapshot does not save back to itself");
  for (int i = 0; i < 3; ++i) w.step();
  for (BodyId id : w.bodies())
    if (!w.centerOfMass(id).allFinite() || !std::isfinite(w.kineticEnergy(id)))
      throw PropertyViolation("an accepted snapshot has non-finite bodies after 3 steps");
}

}  // namespace chimera::fuzz
