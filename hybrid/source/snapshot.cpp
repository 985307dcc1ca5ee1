// Snapshots: the world as bytes and back (hybrid/README.md, "Snapshots").
//
// Layout (all integers and floats little-endian, floats as their IEEE-754 bits):
//   "CHIMSNAP" (8 bytes), u32 version, u32 section count,
//   per section: u32 tag (four ASCII letters), u64 payload length, payload,
//   u32 CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) of every byte before it.
// Sections, in this order: SETT settings, TMPL cluster templates given explicitly (fragments',
// users'), STAT static geometry, BODY bodies, ROPE ropes, ORDR the ignore list, the order of
// Bullet's collision objects (with their broadphase ids) and of the particle groups, JOIN
// joints, WRLD queues, regions, counters, the previous step's touching pairs and the energy
// ledger, CONT Bullet's contact manifolds.
//
// Restore parses into a fresh world and swaps it in at the end: any refusal leaves this world
// as it was.
#include "world_impl.h"

#include <array>
#include <bit>
#include <cstring>
#include <numbers>
#include <string>

namespace chimera {

using detail::Body;
using detail::fail;
using detail::fromBt;
using detail::kNone;

namespace {

constexpr char kMagic[8] = {'C', 'H', 'I', 'M', 'S', 'N', 'A', 'P'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kSectionCount = 9;
// Slots of static geometry, ropes and joints a snapshot may hold (bodies: limits::kMaxBodies).
constexpr std::size_t kMaxOtherSlots = std::size_t(1) << 20;

constexpr std::uint32_t tag(const char* s) {
  return std::uint32_t(std::uint8_t(s[0])) | std::uint32_t(std::uint8_t(s[1])) << 8 |
         std::uint32_t(std::uint8_t(s[2])) << 16 | std::uint32_t(std::uint8_t(s[3])) << 24;
}
constexpr const char* kSectionNames[kSectionCount] = {"SETT", "TMPL", "STAT", "BODY", "ROPE",
                                                      "ORDR", "JOIN", "WRLD", "CONT"};

// A Bullet collision object of the world as the snapshot names it: a body slot, or 1 << 32 |
// a static slot.
std::uint64_t objectKey(const btCollisionObject* c) {
  return c->getUserIndex() >= 0 ? std::uint64_t(std::uint32_t(c->getUserIndex()))
                                : (std::uint64_t(1) << 32) | std::uint32_t(c->getUserIndex2());
}

// CRC-32 by a byte table (the bitwise definition, tabulated once at compile time).
constexpr std::array<std::uint32_t, 256> kCrcTable = [] {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    t[n] = c;
  }
  return t;
}();

std::uint32_t crc32(std::span<const std::uint8_t> bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  return ~c;
}

// ---- writing -----------------------------------------------------------------------------

struct Writer {
  std::vector<std::uint8_t> out;
  std::size_t sectionStart = 0;

  void u8(std::uint8_t v) { out.push_back(v); }
  void b(bool v) { u8(v ? 1 : 0); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
  }
  void i32(int v) { u32(std::uint32_t(v)); }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
  }
  void f32(float v) { u32(std::bit_cast<std::uint32_t>(v)); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void vec(const Vec3& v) {
    f32(v.x());
    f32(v.y());
    f32(v.z());
  }
  void quat(const Quat& q) {
    f32(q.x());
    f32(q.y());
    f32(q.z());
    f32(q.w());
  }
  void pose(const Pose& p) {
    vec(p.position);
    quat(p.orientation);
  }
  void count(std::size_t n) { u32(std::uint32_t(n)); }
  void filter(const CollisionFilter& f) {
    u32(f.layer);
    u32(f.mask);
  }
  void material(const Material& m) {
    f32(m.friction);
    f32(m.restitution);
  }
  void pmaterial(const pbd::Material& m) {
    f32(m.staticFriction);
    f32(m.kineticFriction);
    f32(m.restitution);
  }
  void transform(const btTransform& t) {
    vec(fromBt(t.getOrigin()));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) f32(t.getBasis()[r][c]);
  }
  template <class Tag>
  void handle(const Handle<Tag>& h) {
    u32(h.index);
    u32(h.generation);
  }
  template <class Tag>
  void pool(const chimera::detail::SlotPool<Tag>& p) {
    const auto s = p.state();
    count(s.generations.size());
    for (std::size_t i = 0; i < s.generations.size(); ++i) {
      u32(s.generations[i]);
      u8(s.alive[i]);
    }
    count(s.freeList.size());
    for (std::uint32_t i : s.freeList) u32(i);
  }
  void shape(const bridge::ShapeDesc& s) {
    u8(std::uint8_t(s.type));
    vec(s.halfExtents);
    f32(s.radius);
    f32(s.halfHeight);
    i32(s.axis);
    f32(s.margin);
    count(s.points.size());
    for (const Vec3& p : s.points) vec(p);
    count(s.triangles.size());
    for (const auto& t : s.triangles)
      for (std::uint32_t k : t) u32(k);
    count(s.children.size());
    for (const bridge::ShapeChild& c : s.children) {
      pose(c.pose);
      shape(c.shape);
    }
  }
  void cluster(const bridge::ClusterSettings& c) {
    f32(c.particleRadius);
    u8(std::uint8_t(c.model));
    f32(c.shapeMatchStiffness);
    b(c.diagonalLinks);
    f32(c.linkCompliance);
    b(c.breakable);
    f32(c.breakForce);
    f32(c.breakStrain);
    u32(c.maxParticles);
    u32(c.minFragmentParticles);
    pmaterial(c.material);
    u8(std::uint8_t(c.smallFragments));
    f32(c.debrisLifetime);
    count(c.preFracture.seeds.size());
    for (const Vec3& p : c.preFracture.seeds) vec(p);
    u32(c.preFracture.pieces);
    f32(c.preFracture.weakening);
  }
  void carry(const pbd::GroupCarry& c) {
    count(c.broken.size());
    for (std::uint8_t v : c.broken) u8(v);
    count(c.rotations.size());
    for (std::size_t k = 0; k < c.rotations.size(); ++k) {
      quat(c.rotations[k]);
      u8(c.tracked[k]);
      vec(c.momentum[k]);
      vec(c.angularMomentum[k]);
    }
    b(c.quarantined);
  }
  void group(const pbd::ParticleWorld& pw, pbd::GroupHandle g) {
    const auto x = pw.positions(g);
    const auto v = pw.velocities(g);
    count(x.size());
    for (const Vec3& p : x) vec(p);
    for (const Vec3& p : v) vec(p);
    carry(pw.groupCarry(g));
  }
  void begin(std::uint32_t t) {
    u32(t);
    sectionStart = out.size();
    u64(0);
  }
  void end() {
    const std::uint64_t n = out.size() - sectionStart - 8;
    for (int i = 0; i < 8; ++i) out[sectionStart + std::size_t(i)] = std::uint8_t(n >> (8 * i));
  }
};

// ---- reading -----------------------------------------------------------------------------

struct Reader {
  std::span<const std::uint8_t> d;
  std::size_t pos = 0;
  const char* section = "header";
  std::string where;  // the record being read, e.g. "bodies[3]"

  [[noreturn]] void bad(const std::string& field, const std::string& why) const {
    std::string s = std::string("snapshot section ") + section;
    if (!where.empty()) s += ", " + where;
    throw Error(s + ": " + field + ": " + why);
  }
  void need(std::size_t n, const char* field) const {
    if (d.size() - pos < n)
      bad(field, "truncated (needs " + std::to_string(n) + " bytes at offset " +
                     std::to_string(pos) + ", " + std::to_string(d.size() - pos) + " left)");
  }
  std::uint8_t u8(const char* f) {
    need(1, f);
    return d[pos++];
  }
  bool b(const char* f) {
    const std::uint8_t v = u8(f);
    if (v > 1) bad(f, "boolean byte is " + std::to_string(v) + ", must be 0 or 1");
    return v != 0;
  }
  std::uint32_t u32(const char* f) {
    need(4, f);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(d[pos + std::size_t(i)]) << (8 * i);
    pos += 4;
    return v;
  }
  int i32(const char* f) { return int(u32(f)); }
  std::uint64_t u64(const char* f) {
    need(8, f);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t(d[pos + std::size_t(i)]) << (8 * i);
    pos += 8;
    return v;
  }
  float f32(const char* f) {
    const float v = std::bit_cast<float>(u32(f));
    if (!std::isfinite(v)) bad(f, "is not finite");
    return v;
  }
  // A float that may be +infinity (ClusterSettings' break thresholds), never NaN.
  float f32OrInf(const char* f) {
    const float v = std::bit_cast<float>(u32(f));
    if (std::isnan(v) || v == -std::numeric_limits<float>::infinity())
      bad(f, "is NaN or -infinity");
    return v;
  }
  double f64(const char* f) {
    const double v = std::bit_cast<double>(u64(f));
    if (!std::isfinite(v)) bad(f, "is not finite");
    return v;
  }
  Vec3 vec(const char* f) {
    const float x = f32(f), y = f32(f), z = f32(f);
    return {x, y, z};
  }
  Quat quat(const char* f) {
    const float x = f32(f), y = f32(f), z = f32(f), w = f32(f);
    const Quat q(w, x, y, z);
    if (std::fabs(q.norm() - 1.0f) > 1e-3f)
      bad(f, "quaternion has norm " + std::to_string(q.norm()) + ", must be unit");
    return q;
  }
  Pose pose(const char* f) {
    Pose p;
    p.position = vec(f);
    p.orientation = quat(f);
    return p;
  }
  // A count of elements of at least `bytesEach` bytes each: no larger than what is left.
  std::uint32_t count(const char* f, std::size_t bytesEach) {
    const std::uint32_t n = u32(f);
    if (std::uint64_t(n) * bytesEach > d.size() - pos)
      bad(f, "count " + std::to_string(n) + " exceeds the " + std::to_string(d.size() - pos) +
                 " bytes left");
    return n;
  }
  CollisionFilter filter(const char* f) {
    CollisionFilter c;
    c.layer = u32(f);
    c.mask = u32(f);
    return c;
  }
  Material material(const char* f) {
    Material m;
    m.friction = f32(f);
    m.restitution = f32(f);
    return m;
  }
  pbd::Material pmaterial(const char* f) {
    pbd::Material m;
    m.staticFriction = f32(f);
    m.kineticFriction = f32(f);
    m.restitution = f32(f);
    return m;
  }
  btTransform transform(const char* f) {
    const Vec3 o = vec(f);
    btMatrix3x3 m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m[r][c] = f32(f);
    const btMatrix3x3 e = m * m.transpose();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        if (std::fabs(e[r][c] - (r == c ? 1.0f : 0.0f)) > 1e-3f)
          bad(f, "rotation matrix is not orthonormal (within 1e-3)");
    if (m.determinant() < 0.0f) bad(f, "rotation matrix is a reflection");
    return btTransform(m, detail::bt(o));
  }
  template <class Tag>
  Handle<Tag> handle(const char* f) {
    Handle<Tag> h;
    h.index = u32(f);
    h.generation = u32(f);
    return h;
  }
  template <class Tag>
  void pool(chimera::detail::SlotPool<Tag>& p, const char* f, std::size_t maxSlots) {
    typename chimera::detail::SlotPool<Tag>::State s;
    const std::uint32_t n = count(f, 5);
    if (n > maxSlots)
      bad(f, std::to_string(n) + " slots exceed the limit " + std::to_string(maxSlots));
    s.generations.resize(n);
    s.alive.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      s.generations[i] = u32(f);
      s.alive[i] = std::uint8_t(b(f));
    }
    const std::uint32_t k = count(f, 4);
    s.freeList.resize(k);
    for (std::uint32_t i = 0; i < k; ++i) s.freeList[i] = u32(f);
    try {
      p.setState(s, f);
    } catch (const Error& e) {
      bad(f, e.what());
    }
  }
  bridge::ShapeDesc shape(const char* f, int depth = 0) {
    bridge::ShapeDesc s;
    const std::uint8_t t = u8(f);
    if (t > std::uint8_t(bridge::ShapeType::TriangleMesh))
      bad(f, "shape type " + std::to_string(t) + " is not a ShapeType");
    s.type = bridge::ShapeType(t);
    s.halfExtents = vec(f);
    s.radius = f32(f);
    s.halfHeight = f32(f);
    s.axis = i32(f);
    s.margin = f32(f);
    s.points.resize(count(f, 12));
    for (Vec3& p : s.points) p = vec(f);
    s.triangles.resize(count(f, 12));
    for (auto& tri : s.triangles)
      for (std::uint32_t& k : tri) k = u32(f);
    const std::uint32_t nc = count(f, 30);
    if (nc > 0 && depth > 0) bad(f, "a compound child has children (nested compounds)");
    s.children.resize(nc);
    for (bridge::ShapeChild& c : s.children) {
      c.pose = pose(f);
      c.shape = shape(f, depth + 1);
    }
    return s;
  }
  bridge::ClusterSettings cluster(const char* f) {
    bridge::ClusterSettings c;
    c.particleRadius = f32(f);
    const std::uint8_t m = u8(f);
    if (m > std::uint8_t(bridge::ClusterModel::Both))
      bad(f, "cluster model " + std::to_string(m) + " is not a ClusterModel");
    c.model = bridge::ClusterModel(m);
    c.shapeMatchStiffness = f32(f);
    c.diagonalLinks = b(f);
    c.linkCompliance = f32(f);
    c.breakable = b(f);
    c.breakForce = f32OrInf(f);
    c.breakStrain = f32OrInf(f);
    c.maxParticles = u32(f);
    c.minFragmentParticles = u32(f);
    c.material = pmaterial(f);
    const std::uint8_t small = u8(f);
    if (small > std::uint8_t(bridge::SmallFragments::Debris))
      bad(f, "small fragments " + std::to_string(small) + " is not a SmallFragments");
    c.smallFragments = bridge::SmallFragments(small);
    c.debrisLifetime = f32(f);
    c.preFracture.seeds.resize(count(f, 12));
    for (Vec3& p : c.preFracture.seeds) p = vec(f);
    c.preFracture.pieces = u32(f);
    c.preFracture.weakening = f32(f);
    return c;
  }
  pbd::GroupCarry carry(const char* f) {
    pbd::GroupCarry c;
    c.broken.resize(count(f, 1));
    for (std::uint8_t& v : c.broken) v = std::uint8_t(b(f));
    const std::uint32_t n = count(f, 41);
    c.rotations.resize(n);
    c.tracked.resize(n);
    c.momentum.resize(n);
    c.angularMomentum.resize(n);
    for (std::uint32_t k = 0; k < n; ++k) {
      c.rotations[k] = quat(f);
      c.tracked[k] = std::uint8_t(b(f));
      c.momentum[k] = vec(f);
      c.angularMomentum[k] = vec(f);
    }
    c.quarantined = b(f);
    return c;
  }
  std::uint32_t enumValue(const char* f, std::uint32_t last) {
    const std::uint8_t v = u8(f);
    if (v > last)
      bad(f, "value " + std::to_string(v) + " is out of range (0 to " + std::to_string(last) + ")");
    return v;
  }
};

// A particle group's saved state.
struct GroupState {
  std::vector<Vec3> x, v;
  pbd::GroupCarry carry;
};

GroupState readGroup(Reader& r) {
  GroupState g;
  const std::uint32_t n = r.count("particle count", 24);
  g.x.resize(n);
  g.v.resize(n);
  for (Vec3& p : g.x) p = r.vec("positions");
  for (Vec3& p : g.v) p = r.vec("velocities");
  g.carry = r.carry("group carry");
  return g;
}

void applyGroup(Reader& r, pbd::ParticleWorld& pw, pbd::GroupHandle g, const GroupState& s) {
  try {
    pw.setPositions(g, s.x);
    pw.setVelocities(g, s.v);
    pw.setGroupCarry(g, s.carry);
  } catch (const Error& e) {
    r.bad("particle state", e.what());
  }
}

void writeSettings(Writer& w, const HybridSettings& s) {
  w.vec(s.gravity);
  w.f32(s.fixedDt);
  w.i32(s.substeps);
  w.i32(s.solverIterations);
  const pbd::WorldSettings& p = s.particles;
  w.vec(p.gravity);
  w.i32(p.substeps);
  w.f32(p.linearDamping);
  w.f32(p.restitutionThresholdFactor);
  w.f32(p.contactMargin);
  w.i32(p.preStabilizationIterations);
  w.f32(p.preStabilizationTolerance);
  w.f32(p.maxSubstepTravel);
  w.b(p.contactSummaries);
  w.i32(p.threads);
  w.u32(s.particleBudget);
  w.f32(s.contactSlop);
  w.b(s.planeMultipointContacts);
  w.b(s.rigidSplitImpulse);
  w.f32(s.supportMassRatio);
  w.b(s.energyLedger);
  w.f32(s.ccdMotion);
  w.b(s.autoCcd);
  w.b(s.contactEvents);
  w.u32(s.maxFracturesPerStep);
  w.u32(s.maxSwitchesPerStep);
}

HybridSettings readSettings(Reader& r) {
  HybridSettings s;
  s.gravity = r.vec("gravity");
  s.fixedDt = r.f32("fixedDt");
  s.substeps = r.i32("substeps");
  s.solverIterations = r.i32("solverIterations");
  pbd::WorldSettings& p = s.particles;
  p.gravity = r.vec("particles.gravity");
  p.substeps = r.i32("particles.substeps");
  p.linearDamping = r.f32("particles.linearDamping");
  p.restitutionThresholdFactor = r.f32("particles.restitutionThresholdFactor");
  p.contactMargin = r.f32("particles.contactMargin");
  p.preStabilizationIterations = r.i32("particles.preStabilizationIterations");
  p.preStabilizationTolerance = r.f32("particles.preStabilizationTolerance");
  p.maxSubstepTravel = r.f32("particles.maxSubstepTravel");
  p.contactSummaries = r.b("particles.contactSummaries");
  p.threads = r.i32("particles.threads");
  s.particleBudget = r.u32("particleBudget");
  s.contactSlop = r.f32("contactSlop");
  s.planeMultipointContacts = r.b("planeMultipointContacts");
  s.rigidSplitImpulse = r.b("rigidSplitImpulse");
  s.supportMassRatio = r.f32("supportMassRatio");
  s.energyLedger = r.b("energyLedger");
  s.ccdMotion = r.f32("ccdMotion");
  s.autoCcd = r.b("autoCcd");
  s.contactEvents = r.b("contactEvents");
  s.maxFracturesPerStep = r.u32("maxFracturesPerStep");
  s.maxSwitchesPerStep = r.u32("maxSwitchesPerStep");
  return s;
}

void writeTemplate(Writer& w, const bridge::ClusterTemplate& t) {
  w.shape(t.shape);
  w.f32(t.massProperties.mass);
  w.vec(t.massProperties.inertia);
  w.cluster(t.settings);
  w.count(t.restOffsets.size());
  for (std::size_t i = 0; i < t.restOffsets.size(); ++i) {
    w.vec(t.restOffsets[i]);
    w.f32(t.masses[i]);
  }
  w.count(t.links.size());
  for (const bridge::ClusterLink& l : t.links) {
    w.u32(l.a);
    w.u32(l.b);
    w.f32(l.restLength);
    w.b(l.acrossPieces);
  }
  w.count(t.pieces.size());
  for (std::uint32_t k : t.pieces) w.u32(k);
  w.count(t.pieceSeeds.size());
  for (const Vec3& p : t.pieceSeeds) w.vec(p);
  w.vec(t.samplingShift);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) w.f32(t.inertiaMap(r, c));
  w.u8(std::uint8_t(t.samplingPath));
  w.f32(t.mapBlend);
  w.f32(t.surfaceOvershoot);
}

std::shared_ptr<const bridge::ClusterTemplate> readTemplate(Reader& r) {
  auto t = std::make_shared<bridge::ClusterTemplate>();
  t->shape = r.shape("shape");
  t->massProperties.mass = r.f32("massProperties.mass");
  t->massProperties.inertia = r.vec("massProperties.inertia");
  if (!(t->massProperties.mass > 0.0f)) r.bad("massProperties.mass", "must be > 0");
  t->settings = r.cluster("settings");
  if (!(t->settings.particleRadius > 0.0f)) r.bad("settings.particleRadius", "must be > 0");
  const std::uint32_t n = r.count("restOffsets", 16);
  if (n == 0) r.bad("restOffsets", "a template has at least one particle");
  t->restOffsets.resize(n);
  t->masses.resize(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    t->restOffsets[i] = r.vec("restOffsets");
    t->masses[i] = r.f32("masses");
    if (!(t->masses[i] > 0.0f)) r.bad("masses", "must be > 0");
  }
  t->links.resize(r.count("links", 13));
  for (bridge::ClusterLink& l : t->links) {
    l.a = r.u32("links.a");
    l.b = r.u32("links.b");
    l.restLength = r.f32("links.restLength");
    l.acrossPieces = r.b("links.acrossPieces");
    if (l.a >= n || l.b >= n || l.a == l.b)
      r.bad("links", "particle indices " + std::to_string(l.a) + ", " + std::to_string(l.b) +
                         " out of range or equal (" + std::to_string(n) + " particles)");
    if (!(l.restLength > 0.0f)) r.bad("links.restLength", "must be > 0");
  }
  t->pieceSeeds.clear();
  t->pieces.resize(r.count("pieces", 4));
  for (std::uint32_t& k : t->pieces) k = r.u32("pieces");
  t->pieceSeeds.resize(r.count("pieceSeeds", 12));
  for (Vec3& p : t->pieceSeeds) p = r.vec("pieceSeeds");
  if (!t->pieces.empty() && t->pieces.size() != n)
    r.bad("pieces", std::to_string(t->pieces.size()) + " piece indices for " + std::to_string(n) +
                        " particles");
  // A shape-matching template has no links (its groups get no distance constraints, which the
  // fracture's reading of the links would then miss).
  if (t->settings.model == bridge::ClusterModel::ShapeMatching && !t->links.empty())
    r.bad("links", std::to_string(t->links.size()) + " links in a ShapeMatching template");
  t->samplingShift = r.vec("samplingShift");
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) t->inertiaMap(i, c) = r.f32("inertiaMap");
  t->samplingPath = bridge::SamplingPath(
      r.enumValue("samplingPath", std::uint32_t(bridge::SamplingPath::BlendedMap)));
  t->mapBlend = r.f32("mapBlend");
  t->surfaceOvershoot = r.f32("surfaceOvershoot");
  return t;
}

// What a body's cluster template is.
enum class TemplateSource : std::uint8_t {
  None,   // a fragment too small for a template
  Cache,  // sampled from the definition (the template cache rebuilds it)
  Table   // given (BodyDef::clusterTemplate): an entry of section TMPL
};

}  // namespace

// ---- save ------------------------------------------------------------------------------------

std::vector<std::uint8_t> HybridWorld::saveSnapshot() const {
  const Impl& w = *impl_;
  Writer o;
  for (char c : kMagic) o.u8(std::uint8_t(c));
  o.u32(kVersion);
  o.u32(kSectionCount);

  o.begin(tag("SETT"));
  writeSettings(o, w.settings);
  o.end();

  // Explicit templates, each once (bodies share them by index).
  std::vector<const bridge::ClusterTemplate*> table;
  auto tableIndex = [&](const bridge::ClusterTemplate* t) {
    for (std::size_t i = 0; i < table.size(); ++i)
      if (table[i] == t) return std::uint32_t(i);
    table.push_back(t);
    return std::uint32_t(table.size() - 1);
  };
  for (const Body& b : w.bodies)
    if (b.alive && b.def.clusterTemplate) tableIndex(b.def.clusterTemplate.get());
  o.begin(tag("TMPL"));
  o.count(table.size());
  for (const bridge::ClusterTemplate* t : table) writeTemplate(o, *t);
  o.end();

  o.begin(tag("STAT"));
  o.pool(w.staticSlots);
  for (std::uint32_t i = 0; i < w.statics.size(); ++i) {
    if (!w.staticSlots.alive(i)) continue;
    const detail::StaticGeometry& g = w.statics[i];
    o.u8(g.kind);
    o.filter(g.filter);
    o.b(g.sensor);
    o.material(g.material);
    if (g.kind == 0) {
      o.vec(g.normal);
      o.f32(g.offset);
    } else if (g.kind == 1) {
      o.vec(g.half);
      o.pose(g.pose);
    } else {
      o.count(g.vertices.size());
      for (const Vec3& v : g.vertices) o.vec(v);
      o.count(g.triangles.size());
      for (const auto& t : g.triangles)
        for (std::uint32_t k : t) o.u32(k);
    }
  }
  o.end();

  o.begin(tag("BODY"));
  o.pool(w.bodySlots);
  for (std::uint32_t i = 0; i < w.bodies.size(); ++i) {
    const Body& b = w.bodies[i];
    if (!b.alive) continue;
    const BodyDef& d = b.def;
    o.shape(d.shape);
    o.f32(d.mass);
    o.material(d.material);
    o.pose(d.pose);
    o.vec(d.linearVelocity);
    o.vec(d.angularVelocity);
    o.cluster(d.cluster);
    const TemplateSource src = d.clusterTemplate ? TemplateSource::Table
                               : b.cluster       ? TemplateSource::Cache
                                                 : TemplateSource::None;
    o.u8(std::uint8_t(src));
    o.u32(src == TemplateSource::Table ? tableIndex(d.clusterTemplate.get()) : 0u);
    o.u8(std::uint8_t(d.representation));
    const Policies& p = d.policies;
    o.b(p.impact.enabled);
    o.f32(p.impact.threshold);
    o.b(p.rest.enabled);
    o.f32(p.rest.residual);
    o.f32(p.rest.strainRate);
    o.f32(p.rest.speed);
    o.i32(p.rest.frames);
    o.b(p.fracture.enabled);
    o.u32(p.fracture.minParticlesForTemplate);
    o.b(p.regionOfInterest);
    o.b(p.budget);
    o.b(d.ccd);
    o.filter(d.filter);
    o.u8(std::uint8_t(d.motion));
    o.b(d.sensor);
    // A fragment whose hull Bullet could not take is a sphere (switching.cpp): its radius.
    const btCollisionShape* shape = b.rigid.shape.get();
    o.f32(d.shape.type != bridge::ShapeType::Sphere &&
                  shape->getShapeType() == SPHERE_SHAPE_PROXYTYPE
              ? static_cast<const btSphereShape*>(shape)->getRadius()
              : 0.0f);
    o.vec(b.rigid.localInertia);
    // Bullet's state (also while the body is particles: it is what the body left Bullet with).
    const btRigidBody& rb = *b.rigid.body;
    o.transform(rb.getWorldTransform());
    o.transform(rb.getInterpolationWorldTransform());
    o.vec(fromBt(rb.getLinearVelocity()));
    o.vec(fromBt(rb.getAngularVelocity()));
    o.vec(fromBt(rb.getInterpolationLinearVelocity()));
    o.vec(fromBt(rb.getInterpolationAngularVelocity()));
    o.i32(rb.getActivationState());
    o.f32(rb.getDeactivationTime());
    // What a game may have changed through bulletBody().
    o.f32(rb.getLinearSleepingThreshold());
    o.f32(rb.getAngularSleepingThreshold());
    o.f32(rb.getLinearDamping());
    o.f32(rb.getAngularDamping());
    o.f32(rb.getFriction());
    o.f32(rb.getRestitution());
    o.pose(b.rigid.lastFinite);
    o.b(b.rigid.quarantined);
    o.u64(b.rigid.supportMark);
    o.u64(b.rigid.liftMark);
    o.f32(b.rigid.lift);
    o.u64(b.rigid.stackMark);
    o.u8(std::uint8_t(b.rep));
    o.pose(b.particle.pose);
    o.u32(b.particle.lastContacts);
    o.b(b.particle.contactsKnown);
    if (b.rep == Representation::Particles) o.group(w.particles, b.particle.group);
    o.vec(b.proxy.deferredImpulse);
    o.vec(b.proxy.deferredTorque);
    o.b(b.pending.queued);
    o.u8(std::uint8_t(b.pending.to));
    o.u8(std::uint8_t(b.pending.cause));
    o.b(b.pending.fracture);
    o.i32(b.policy.restFrames);
    o.u64(b.policy.framesInRep);
    o.vec(b.force);
    o.vec(b.torque);
    o.pose(b.kinematicTarget);
    o.b(b.targetPending);
  }
  o.end();

  o.begin(tag("ROPE"));
  o.pool(w.ropeSlots);
  for (std::uint32_t i = 0; i < w.ropes.size(); ++i) {
    if (!w.ropeSlots.alive(i)) continue;
    const detail::Rope& r = w.ropes[i];
    const RopeDef& d = r.def;
    o.count(d.points.size());
    for (const Vec3& p : d.points) o.vec(p);
    o.f32(d.mass);
    o.f32(d.radius);
    o.f32(d.compliance);
    o.material(d.material);
    o.handle(d.startBody);
    o.handle(d.endBody);
    o.vec(d.startLocal);
    o.vec(d.endLocal);
    o.filter(d.filter);
    o.u32(r.startBody);
    o.u32(r.endBody);
    o.group(w.particles, r.group);
  }
  o.end();

  // Bullet's collision objects and the particle groups, in their worlds' order (the order the
  // solvers visit them in).
  o.begin(tag("ORDR"));
  // The ignore list first: Bullet's broadphase asks the pair filter when objects are added.
  o.count(w.ignoredPairs.size());
  for (std::uint64_t k : w.ignoredPairs) o.u64(k);
  const btCollisionObjectArray& objects = w.world->getCollisionObjectArray();
  // The rank of each object's broadphase id (the order of the ids decides which object of a
  // pair is body 0 of its contact manifold; the values themselves count every proxy ever made).
  std::vector<int> uids;
  for (int k = 0; k < objects.size(); ++k)
    uids.push_back(objects[k]->getBroadphaseHandle()->m_uniqueId);
  std::vector<int> sortedUids = uids;
  std::sort(sortedUids.begin(), sortedUids.end());
  o.count(std::size_t(objects.size()));
  for (int k = 0; k < objects.size(); ++k) {
    const btCollisionObject* c = objects[k];
    const bool isBody = c->getUserIndex() >= 0;
    o.b(!isBody);
    o.u32(std::uint32_t(isBody ? c->getUserIndex() : c->getUserIndex2()));
    o.u32(
        std::uint32_t(std::lower_bound(sortedUids.begin(), sortedUids.end(), uids[std::size_t(k)]) -
                      sortedUids.begin()));
  }
  const std::vector<pbd::GroupHandle> groups = w.particles.groups();
  // Group owners: body slots, or rope slots (ropes have no owner; found by handle).
  o.count(groups.size());
  for (const pbd::GroupHandle& g : groups) {
    std::uint32_t rope = kNone;
    for (std::uint32_t i = 0; i < w.ropes.size() && rope == kNone; ++i)
      if (w.ropeSlots.alive(i) && w.ropes[i].group == g) rope = i;
    std::uint32_t body = kNone;
    if (rope == kNone)
      for (std::uint32_t i : w.particleBodies)
        if (w.bodies[i].particle.group == g) body = i;
    std::uint32_t debris = kNone;
    if (rope == kNone && body == kNone)
      for (std::uint32_t k = 0; k < w.debrisGroups.size() && debris == kNone; ++k)
        if (w.debrisGroups[k] == g) debris = k;
    // Kinds: 0 a particle body, 1 a rope, 2 debris (no owner: its whole definition).
    o.u8(rope != kNone ? 1 : debris != kNone ? 2 : 0);
    if (debris == kNone) {
      o.u32(rope != kNone ? rope : body);
      continue;
    }
    o.u64(w.debrisExpiry[debris]);
    o.pmaterial(w.debrisLook[debris].material);
    o.filter(w.debrisLook[debris].filter);
    o.b(w.debrisLook[debris].sensor);
    const auto x = w.particles.positions(g);
    const auto v = w.particles.velocities(g);
    const auto m = w.particles.masses(g);
    const auto rad = w.particles.radii(g);
    o.count(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) {
      o.vec(x[k]);
      o.vec(v[k]);
      o.f32(m[k]);
      o.f32(rad[k]);
    }
  }
  o.end();

  o.begin(tag("JOIN"));
  o.pool(w.jointSlots);
  for (std::uint32_t i = 0; i < w.joints.size(); ++i) {
    if (!w.jointSlots.alive(i)) continue;
    const detail::Joint& j = w.joints[i];
    o.u8(std::uint8_t(j.def.kind));
    o.handle(j.def.bodyA);
    o.handle(j.def.bodyB);
    o.vec(j.def.anchorA);
    o.vec(j.def.anchorB);
    o.vec(j.def.axis);
    o.b(j.def.limited);
    o.f32(j.def.lower);
    o.f32(j.def.upper);
    o.quat(j.frameA);
    o.quat(j.frameB);
  }
  o.end();

  o.begin(tag("WRLD"));
  for (const std::vector<std::uint32_t>* q :
       {&w.pendingSwitches, &w.pendingFractures, &w.pendingTargets, &w.loaded, &w.deferredSwitches,
        &w.deferredFractures}) {
    o.count(q->size());
    for (std::uint32_t i : *q) o.u32(i);
  }
  o.count(w.roiBoxes.size());
  for (const Aabb& a : w.roiBoxes) {
    o.vec(a.min);
    o.vec(a.max);
  }
  o.count(w.roiCentres.size());
  for (std::size_t k = 0; k < w.roiCentres.size(); ++k) {
    o.vec(w.roiCentres[k]);
    o.f32(w.roiRadii[k]);
  }
  o.u64(w.steps);
  o.b(w.layoutChanged);
  o.b(w.anyForce);
  o.u64(w.supportStamp);
  o.u64(w.supportStep);
  o.u64(w.liftStamp);
  o.u64(w.stackStamp);
  o.count(w.contactsPrev.size());
  for (const detail::PairContact& c : w.contactsPrev) {
    o.u64(c.key);
    o.f32(c.impulse);
    o.f32(c.depth);
    o.vec(c.push);
    o.vec(c.point);
    o.vec(c.normal);
    o.u32(c.contacts);
    o.b(c.sensor);
  }
  o.count(w.ledgerBody.size());
  for (double e : w.ledgerBody) o.f64(e);
  o.f64(w.ledgerEnd);
  o.b(w.ledgerValid);
  o.end();

  // Bullet's contact cache: the manifolds with points, in the dispatcher's order, each point
  // whole (its warm-starting impulses included).
  o.begin(tag("CONT"));
  btDispatcher& dispatcher = *w.world->getDispatcher();
  std::uint32_t manifolds = 0;
  for (int k = 0; k < dispatcher.getNumManifolds(); ++k)
    manifolds += dispatcher.getManifoldByIndexInternal(k)->getNumContacts() > 0 ? 1u : 0u;
  o.u32(manifolds);
  for (int k = 0; k < dispatcher.getNumManifolds(); ++k) {
    const btPersistentManifold& m = *dispatcher.getManifoldByIndexInternal(k);
    if (m.getNumContacts() == 0) continue;
    o.u64(objectKey(m.getBody0()));
    o.u64(objectKey(m.getBody1()));
    o.i32(m.getNumContacts());
    for (int q = 0; q < m.getNumContacts(); ++q) {
      const btManifoldPoint& p = m.getContactPoint(q);
      for (const btVector3* v :
           {&p.m_localPointA, &p.m_localPointB, &p.m_positionWorldOnB, &p.m_positionWorldOnA,
            &p.m_normalWorldOnB, &p.m_lateralFrictionDir1, &p.m_lateralFrictionDir2})
        o.vec(fromBt(*v));
      for (float f :
           {p.m_distance1, p.m_combinedFriction, p.m_combinedRollingFriction,
            p.m_combinedSpinningFriction, p.m_combinedRestitution, p.m_appliedImpulse, p.m_prevRHS,
            p.m_appliedImpulseLateral1, p.m_appliedImpulseLateral2, p.m_contactMotion1,
            p.m_contactMotion2, p.m_contactCFM, p.m_contactERP, p.m_frictionCFM})
        o.f32(f);
      for (int i :
           {p.m_partId0, p.m_partId1, p.m_index0, p.m_index1, p.m_contactPointFlags, p.m_lifeTime})
        o.i32(i);
    }
  }
  o.end();

  o.u32(crc32(o.out));
  return std::move(o.out);
}

// ---- restore ---------------------------------------------------------------------------------

void HybridWorld::restoreSnapshot(std::span<const std::uint8_t> bytes) {
  Reader r;
  r.d = bytes;
  // The envelope: magic, version, checksum, before anything is built.
  r.need(8 + 4 + 4 + 4, "header");
  if (std::memcmp(bytes.data(), kMagic, 8) != 0)
    r.bad("magic", "is not \"CHIMSNAP\" (not a Chimera snapshot)");
  r.pos = 8;
  const std::uint32_t version = r.u32("version");
  if (version != kVersion)
    r.bad("version", std::to_string(version) + " is not supported (this build reads " +
                         std::to_string(kVersion) + ")");
  const std::uint32_t sections = r.u32("section count");
  if (sections != kSectionCount)
    r.bad("section count",
          std::to_string(sections) + ", expected " + std::to_string(kSectionCount));
  {
    const std::size_t n = bytes.size() - 4;
    std::uint32_t stored = 0;
    for (int i = 0; i < 4; ++i) stored |= std::uint32_t(bytes[n + std::size_t(i)]) << (8 * i);
    const std::uint32_t actual = crc32(bytes.first(n));
    if (stored != actual)
      r.bad("checksum", "CRC-32 stored " + std::to_string(stored) + " differs from the bytes' " +
                            std::to_string(actual) + " (corrupt or truncated)");
    r.d = bytes.first(n);
  }
  std::size_t sectionEnd = 0;
  auto openSection = [&](int k) {
    r.section = "header";
    r.where.clear();
    const std::uint32_t t = r.u32("section tag");
    const std::uint64_t len = r.u64("section length");
    r.section = kSectionNames[k];
    if (t != tag(kSectionNames[k]))
      r.bad("tag", "section " + std::to_string(k) + " is not " + kSectionNames[k]);
    if (len > r.d.size() - r.pos)
      r.bad("length", std::to_string(len) + " exceeds the " + std::to_string(r.d.size() - r.pos) +
                          " bytes left");
    sectionEnd = r.pos + std::size_t(len);
  };
  auto closeSection = [&]() {
    r.where.clear();
    if (r.pos != sectionEnd)
      r.bad("length", "section parsed " + std::to_string(r.pos) + " of its bytes up to " +
                          std::to_string(sectionEnd) + " (length mismatch)");
  };
  // Section readers see only their own bytes.
  const std::span<const std::uint8_t> all = r.d;
  auto limit = [&]() { r.d = all.first(sectionEnd); };
  auto unlimit = [&]() { r.d = all; };

  // SETT: the fresh world.
  openSection(0);
  limit();
  const HybridSettings settings = readSettings(r);
  closeSection();
  unlimit();
  std::unique_ptr<HybridWorld> fresh;
  try {
    fresh = std::make_unique<HybridWorld>(settings);
  } catch (const Error& e) {
    r.bad("settings", e.what());
  }
  Impl& w = *fresh->impl_;
  w.templates = impl_->templates;  // immutable and shared: saves re-sampling

  // TMPL.
  openSection(1);
  limit();
  std::vector<std::shared_ptr<const bridge::ClusterTemplate>> table(r.count("count", 64));
  for (std::size_t k = 0; k < table.size(); ++k) {
    r.where = "templates[" + std::to_string(k) + "]";
    table[k] = readTemplate(r);
  }
  closeSection();
  unlimit();

  // STAT: in slot order through the public calls (a dead slot gets an empty record and stays
  // free), then the pool's generations and free list.
  openSection(2);
  limit();
  chimera::detail::SlotPool<StaticTag> staticPool;
  r.pool(staticPool, "static slots", kMaxOtherSlots);
  for (std::uint32_t i = 0; i < staticPool.size(); ++i) {
    r.where = "statics[" + std::to_string(i) + "]";
    if (!staticPool.alive(i)) {
      w.staticSlots.acquire();
      w.statics.emplace_back();
      continue;
    }
    const std::uint32_t kind = r.enumValue("kind", 2);
    const CollisionFilter f = r.filter("filter");
    const bool sensor = r.b("sensor");
    const Material m = r.material("material");
    try {
      if (kind == 0) {
        const Vec3 n = r.vec("normal");
        const float off = r.f32("offset");
        fresh->addStaticPlane(n, off, m, f, sensor);
      } else if (kind == 1) {
        const Vec3 half = r.vec("half");
        const Pose pose = r.pose("pose");
        fresh->addStaticBox(half, pose, m, f, sensor);
      } else {
        std::vector<Vec3> vertices(r.count("vertices", 12));
        for (Vec3& v : vertices) v = r.vec("vertices");
        std::vector<std::array<std::uint32_t, 3>> triangles(r.count("triangles", 12));
        for (auto& t : triangles)
          for (std::uint32_t& k : t) k = r.u32("triangles");
        fresh->addStaticMesh(vertices, triangles, m, f, sensor);
      }
    } catch (const Error& e) {
      if (std::string(e.what()).starts_with("snapshot")) throw;
      r.bad("definition", e.what());
    }
  }
  try {
    w.staticSlots.setState(staticPool.state(), "static slots");
  } catch (const Error& e) {
    r.bad("static slots", e.what());
  }
  closeSection();
  unlimit();

  // BODY: the records and their Bullet bodies (out of Bullet's world until ORDR); particle
  // groups are made in ORDR, in the particle world's order.
  openSection(3);
  limit();
  chimera::detail::SlotPool<BodyTag> bodyPool;
  r.pool(bodyPool, "body slots", limits::kMaxBodies);
  w.bodies.resize(bodyPool.size());
  std::vector<GroupState> bodyGroups(bodyPool.size());
  // Bullet's activation state and deactivation time, set again after the joints are realised
  // (realising a Bullet constraint activates its bodies).
  std::vector<std::pair<int, float>> activity(bodyPool.size());
  for (std::uint32_t i = 0; i < bodyPool.size(); ++i) {
    if (!bodyPool.alive(i)) continue;
    r.where = "bodies[" + std::to_string(i) + "]";
    BodyDef d;
    d.shape = r.shape("def.shape");
    d.mass = r.f32("def.mass");
    d.material = r.material("def.material");
    d.pose = r.pose("def.pose");
    d.linearVelocity = r.vec("def.linearVelocity");
    d.angularVelocity = r.vec("def.angularVelocity");
    d.cluster = r.cluster("def.cluster");
    const auto src = TemplateSource(r.enumValue("template source", 2));
    const std::uint32_t ti = r.u32("template index");
    if (src == TemplateSource::Table) {
      if (ti >= table.size())
        r.bad("template index", std::to_string(ti) + " >= " + std::to_string(table.size()));
      d.clusterTemplate = table[ti];
    }
    d.representation = Representation(r.enumValue("def.representation", 1));
    Policies& p = d.policies;
    p.impact.enabled = r.b("def.policies.impact.enabled");
    p.impact.threshold = r.f32("def.policies.impact.threshold");
    p.rest.enabled = r.b("def.policies.rest.enabled");
    p.rest.residual = r.f32("def.policies.rest.residual");
    p.rest.strainRate = r.f32("def.policies.rest.strainRate");
    p.rest.speed = r.f32OrInf("def.policies.rest.speed");
    p.rest.frames = r.i32("def.policies.rest.frames");
    p.fracture.enabled = r.b("def.policies.fracture.enabled");
    p.fracture.minParticlesForTemplate = r.u32("def.policies.fracture.minParticlesForTemplate");
    p.regionOfInterest = r.b("def.policies.regionOfInterest");
    p.budget = r.b("def.policies.budget");
    d.ccd = r.b("def.ccd");
    d.filter = r.filter("def.filter");
    d.motion = Motion(r.enumValue("def.motion", 1));
    d.sensor = r.b("def.sensor");
    const float fallback = r.f32("bullet sphere radius");
    if (fallback < 0.0f) r.bad("bullet sphere radius", "must be >= 0");
    const Vec3 localInertia = r.vec("localInertia");
    try {
      // A fragment Bullet took as a sphere has a hull the checks may refuse: check the rest.
      BodyDef check = d;
      if (fallback > 0.0f) check.shape = bridge::ShapeDesc::sphere(fallback);
      detail::validateBodyDefinition(check, i);
    } catch (const Error& e) {
      r.bad("def", e.what());
    }
    const bool kinematic = d.motion == Motion::Kinematic;
    if (!kinematic && !(localInertia.minCoeff() >= 0.0f)) r.bad("localInertia", "must be >= 0");
    Body& b = w.bodies[i];
    try {
      b.cluster = src == TemplateSource::Table   ? d.clusterTemplate
                  : src == TemplateSource::Cache ? w.clusterFor(d, localInertia)
                                                 : nullptr;
      b.rigid.shape =
          bridge::makeBulletShape(fallback > 0.0f ? bridge::ShapeDesc::sphere(fallback) : d.shape);
    } catch (const Error& e) {
      r.bad("def.shape", e.what());
    }
    const btTransform t = r.transform("bullet transform");
    const btTransform it = r.transform("bullet interpolation transform");
    const Vec3 v = r.vec("bullet linear velocity"), om = r.vec("bullet angular velocity");
    const Vec3 iv = r.vec("bullet interpolation linear velocity");
    const Vec3 iom = r.vec("bullet interpolation angular velocity");
    const int activation = r.i32("bullet activation state");
    if (activation < ACTIVE_TAG || activation > DISABLE_SIMULATION)
      r.bad("bullet activation state", std::to_string(activation) + " is not a Bullet state");
    const float deactivation = r.f32("bullet deactivation time");
    float tuning[6];
    for (float& x : tuning) {
      x = r.f32("bullet sleeping thresholds, damping, friction, restitution");
      if (x < 0.0f)
        r.bad("bullet sleeping thresholds, damping, friction, restitution", "must be >= 0");
    }
    b.rigid.lastFinite = r.pose("lastFinite");
    b.rigid.quarantined = r.b("quarantined");
    b.rigid.supportMark = r.u64("supportMark");
    b.rigid.liftMark = r.u64("liftMark");
    b.rigid.lift = r.f32("lift");
    b.rigid.stackMark = r.u64("stackMark");
    b.rep = Representation(r.enumValue("representation", 1));
    if (b.rep == Representation::Particles && (kinematic || !b.cluster))
      r.bad("representation", "Particles for a body without a template or a kinematic body");
    if (b.rep == Representation::Particles && b.rigid.quarantined)
      r.bad("quarantined", "set for a body in Particles");
    b.particle.pose = r.pose("particle pose");
    b.particle.lastContacts = r.u32("lastContacts");
    b.particle.contactsKnown = r.b("contactsKnown");
    if (b.rep == Representation::Particles) {
      bodyGroups[i] = readGroup(r);
      if (bodyGroups[i].x.size() != b.cluster->size())
        r.bad("particle count", std::to_string(bodyGroups[i].x.size()) +
                                    " differs from the template's " +
                                    std::to_string(b.cluster->size()));
    }
    b.proxy.deferredImpulse = r.vec("deferredImpulse");
    b.proxy.deferredTorque = r.vec("deferredTorque");
    b.pending.queued = r.b("pending.queued");
    b.pending.to = Representation(r.enumValue("pending.to", 1));
    b.pending.cause = SwitchCause(r.enumValue("pending.cause", std::uint32_t(SwitchCause::Budget)));
    b.pending.fracture = r.b("pending.fracture");
    b.policy.restFrames = r.i32("policy.restFrames");
    b.policy.framesInRep = r.u64("policy.framesInRep");
    b.force = r.vec("force");
    b.torque = r.vec("torque");
    b.kinematicTarget = r.pose("kinematicTarget");
    b.targetPending = r.b("targetPending");
    if (kinematic && b.pending.queued && b.pending.to == Representation::Particles)
      r.bad("pending.to", "Particles queued for a kinematic body (it cannot switch)");

    // The btRigidBody, built as createBody and fracture build it, then given its state.
    b.alive = true;
    b.def = d;
    b.rigid.localInertia = localInertia;
    btRigidBody::btRigidBodyConstructionInfo info(
        kinematic ? 0.0f : d.mass, nullptr, b.rigid.shape.get(),
        kinematic ? btVector3(0, 0, 0) : detail::bt(localInertia));
    info.m_startWorldTransform = t;
    info.m_friction = d.material.friction;
    info.m_restitution = d.material.restitution;
    b.rigid.body = std::make_unique<btRigidBody>(info);
    btRigidBody& rb = *b.rigid.body;
    rb.setUserIndex(int(i));
    if (kinematic)
      rb.setCollisionFlags(rb.getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    if (d.sensor)
      rb.setCollisionFlags(rb.getCollisionFlags() | btCollisionObject::CF_NO_CONTACT_RESPONSE);
    detail::configureCcd(rb, d.ccd, w.settings.autoCcd, w.settings.ccdMotion);
    rb.setWorldTransform(t);
    rb.setInterpolationWorldTransform(it);
    rb.setLinearVelocity(detail::bt(v));
    rb.setAngularVelocity(detail::bt(om));
    rb.setInterpolationLinearVelocity(detail::bt(iv));
    rb.setInterpolationAngularVelocity(detail::bt(iom));
    rb.updateInertiaTensor();
    rb.forceActivationState(activation);
    rb.setDeactivationTime(deactivation);
    activity[i] = {activation, deactivation};
    rb.setSleepingThresholds(tuning[0], tuning[1]);
    rb.setDamping(tuning[2], tuning[3]);
    rb.setFriction(tuning[4]);
    rb.setRestitution(tuning[5]);
    w.countPolicies(b, +1);
    ++w.liveBodies;
  }
  try {
    w.bodySlots.setState(bodyPool.state(), "body slots");
  } catch (const Error& e) {
    r.bad("body slots", e.what());
  }
  closeSection();
  unlimit();

  // ROPE: records; groups and pins in ORDR.
  openSection(4);
  limit();
  chimera::detail::SlotPool<RopeTag> ropePool;
  r.pool(ropePool, "rope slots", kMaxOtherSlots);
  w.ropes.resize(ropePool.size());
  std::vector<GroupState> ropeGroups(ropePool.size());
  for (std::uint32_t i = 0; i < ropePool.size(); ++i) {
    if (!ropePool.alive(i)) continue;
    r.where = "ropes[" + std::to_string(i) + "]";
    detail::Rope& rope = w.ropes[i];
    RopeDef& d = rope.def;
    d.points.resize(r.count("def.points", 12));
    for (Vec3& p : d.points) p = r.vec("def.points");
    d.mass = r.f32("def.mass");
    d.radius = r.f32("def.radius");
    d.compliance = r.f32("def.compliance");
    d.material = r.material("def.material");
    d.startBody = r.handle<BodyTag>("def.startBody");
    d.endBody = r.handle<BodyTag>("def.endBody");
    d.startLocal = r.vec("def.startLocal");
    d.endLocal = r.vec("def.endLocal");
    d.filter = r.filter("def.filter");
    try {
      detail::validateRopeDefinition(d);
      detail::validateMaterial(d.material, "RopeDef.material");
    } catch (const Error& e) {
      r.bad("def", e.what());
    }
    rope.startBody = r.u32("startBody");
    rope.endBody = r.u32("endBody");
    for (const std::uint32_t end : {rope.startBody, rope.endBody})
      if (end != kNone &&
          (end >= w.bodies.size() || !w.bodies[end].alive ||
           w.bodies[end].rep != Representation::Rigid || w.bodies[end].rigid.quarantined))
        r.bad("startBody / endBody",
              "body " + std::to_string(end) + " is not a live rigid body in Bullet's world");
    ropeGroups[i] = readGroup(r);
    if (ropeGroups[i].x.size() != d.points.size())
      r.bad("particle count", std::to_string(ropeGroups[i].x.size()) + " differs from the " +
                                  std::to_string(d.points.size()) + " points");
  }
  try {
    w.ropeSlots.setState(ropePool.state(), "rope slots");
  } catch (const Error& e) {
    r.bad("rope slots", e.what());
  }
  closeSection();
  unlimit();

  // ORDR: Bullet's objects in the original's order, then the particle groups.
  openSection(5);
  limit();
  w.ignoredPairs.resize(r.count("ignoredPairs", 8));
  for (std::size_t k = 0; k < w.ignoredPairs.size(); ++k) {
    const std::uint64_t key = r.u64("ignoredPairs");
    const std::uint32_t a = std::uint32_t(key >> 32), b = std::uint32_t(key);
    if (a >= b || b >= w.bodies.size() || !w.bodies[a].alive || !w.bodies[b].alive ||
        (k > 0 && key <= w.ignoredPairs[k - 1]))
      r.bad("ignoredPairs", "pair (" + std::to_string(a) + ", " + std::to_string(b) +
                                ") is not two live bodies in ascending, unique order");
    w.ignoredPairs[k] = key;
  }
  if (!w.ignoredPairs.empty()) w.pushIgnoredPairs();
  for (std::uint32_t i = 0; i < w.statics.size(); ++i)
    if (w.statics[i].body) w.world->removeRigidBody(w.statics[i].body.get());
  {
    std::vector<std::uint8_t> seenBody(w.bodies.size(), 0), seenStatic(w.statics.size(), 0);
    const std::uint32_t n = r.count("bullet objects", 9);
    struct Object {
      btRigidBody* body;
      CollisionFilter filter;
      int uid;
      int activation;
    };
    std::vector<Object> objects;
    for (std::uint32_t k = 0; k < n; ++k) {
      const bool isStatic = r.b("bullet objects");
      const std::uint32_t i = r.u32("bullet objects");
      const int uid = r.i32("bullet objects broadphase rank");
      if (isStatic) {
        if (i >= w.statics.size() || !w.statics[i].body || seenStatic[i])
          r.bad("bullet objects", "static " + std::to_string(i) + " is not live or listed twice");
        seenStatic[i] = 1;
        objects.push_back({w.statics[i].body.get(), w.statics[i].filter, uid, 0});
      } else {
        if (i >= w.bodies.size() || !w.bodies[i].alive || seenBody[i] ||
            w.bodies[i].rep != Representation::Rigid || w.bodies[i].rigid.quarantined)
          r.bad("bullet objects", "body " + std::to_string(i) +
                                      " is not a live rigid body, quarantined or listed twice");
        seenBody[i] = 1;
        Body& b = w.bodies[i];
        objects.push_back(
            {b.rigid.body.get(), b.def.filter, uid, b.rigid.body->getActivationState()});
      }
    }
    // Added in the order of the original's broadphase ids (so every pair orders its two objects
    // as the original's did), then placed in the original's collision object order.
    std::vector<std::uint32_t> byUid(objects.size());
    for (std::uint32_t k = 0; k < byUid.size(); ++k) byUid[k] = k;
    std::sort(byUid.begin(), byUid.end(),
              [&](std::uint32_t a, std::uint32_t b) { return objects[a].uid < objects[b].uid; });
    for (std::size_t k = 1; k < byUid.size(); ++k)
      if (objects[byUid[k]].uid == objects[byUid[k - 1]].uid)
        r.bad("bullet objects broadphase rank",
              "two objects share the rank " + std::to_string(objects[byUid[k]].uid));
    for (std::uint32_t k : byUid) {
      Object& o = objects[k];
      detail::addToBullet(*w.world, *o.body, o.filter);
      if (!o.body->isStaticObject()) o.body->forceActivationState(o.activation);
    }
    btCollisionObjectArray& array = w.world->getCollisionObjectArray();
    for (int k = 0; k < array.size(); ++k) {
      array[k] = objects[std::size_t(k)].body;
      array[k]->setWorldArrayIndex(k);
    }
    for (std::uint32_t i = 0; i < w.bodies.size(); ++i)
      if (w.bodies[i].alive && w.bodies[i].rep == Representation::Rigid &&
          !w.bodies[i].rigid.quarantined && !seenBody[i])
        r.bad("bullet objects", "rigid body " + std::to_string(i) + " is missing");
    for (std::uint32_t i = 0; i < w.statics.size(); ++i)
      if (w.statics[i].body && !seenStatic[i])
        r.bad("bullet objects", "static " + std::to_string(i) + " is missing");
  }
  {
    std::vector<std::uint8_t> seenBody(w.bodies.size(), 0), seenRope(w.ropes.size(), 0);
    const std::uint32_t n = r.count("particle groups", 5);
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t kind = r.enumValue("particle groups kind", 2);
      if (kind == 2) {
        r.where = "debris[" + std::to_string(w.debrisGroups.size()) + "]";
        const std::uint64_t expiry = r.u64("expiry");
        pbd::GroupDef g;
        g.material = r.pmaterial("material");
        g.filter = r.filter("filter");
        g.sensor = r.b("sensor");
        g.particles.resize(r.count("particles", 32));
        if (g.particles.empty()) r.bad("particles", "debris has at least one particle");
        for (pbd::ParticleDef& q : g.particles) {
          q.position = r.vec("position");
          q.velocity = r.vec("velocity");
          q.mass = r.f32("mass");
          q.radius = r.f32("radius");
        }
        try {
          w.debrisGroups.push_back(w.particles.addGroup(g));
        } catch (const Error& e) {
          r.bad("particle group", e.what());
        }
        w.debrisExpiry.push_back(expiry);
        w.debrisLook.push_back({g.material, g.filter, g.sensor});
        w.debrisParticles += std::uint32_t(g.particles.size());
        continue;
      }
      const bool isRope = kind == 1;
      const std::uint32_t i = r.u32("particle groups");
      if (isRope) {
        if (i >= w.ropes.size() || !ropePool.alive(i) || seenRope[i])
          r.bad("particle groups", "rope " + std::to_string(i) + " is not live or listed twice");
        seenRope[i] = 1;
        detail::Rope& rope = w.ropes[i];
        r.where = "ropes[" + std::to_string(i) + "]";
        try {
          rope.group = w.particles.addGroup(detail::ropeGroupDef(rope.def));
          const std::uint32_t particleOf[2] = {0, std::uint32_t(rope.def.points.size() - 1)};
          const std::uint32_t ends[2] = {rope.startBody, rope.endBody};
          const Vec3 locals[2] = {rope.def.startLocal, rope.def.endLocal};
          for (int e = 0; e < 2; ++e) {
            if (ends[e] == kNone) continue;
            Body& b = w.bodies[ends[e]];
            if (!w.ensureProxy(b).isSet())
              fail("body (index ", ends[e], ") has no proxy shape for a rope pin");
            w.particles.attachToProxy(rope.group, particleOf[e], b.proxy.handle, locals[e], 0.0f);
            ++b.proxy.ropePins;
          }
        } catch (const Error& e) {
          r.bad("particle group", e.what());
        }
        applyGroup(r, w.particles, rope.group, ropeGroups[i]);
      } else {
        if (i >= w.bodies.size() || !w.bodies[i].alive || seenBody[i] ||
            w.bodies[i].rep != Representation::Particles)
          r.bad("particle groups",
                "body " + std::to_string(i) + " is not a live particle body or listed twice");
        seenBody[i] = 1;
        Body& b = w.bodies[i];
        r.where = "bodies[" + std::to_string(i) + "]";
        try {
          bridge::RigidState s;
          s.mass = b.def.mass;
          s.inertia = b.rigid.localInertia;
          s.position = b.particle.pose.position;
          s.orientation = b.particle.pose.orientation;
          pbd::GroupDef g = bridge::rigidToCluster(*b.cluster, s);
          g.filter = b.def.filter;
          g.owner = i;
          g.sensor = b.def.sensor;
          b.particle.group = w.particles.addGroup(g);
        } catch (const Error& e) {
          r.bad("particle group", e.what());
        }
        applyGroup(r, w.particles, b.particle.group, bodyGroups[i]);
        w.insertParticleBody(i);
      }
    }
    r.where.clear();
    for (std::uint32_t i = 0; i < w.bodies.size(); ++i)
      if (w.bodies[i].alive && w.bodies[i].rep == Representation::Particles && !seenBody[i])
        r.bad("particle groups", "particle body " + std::to_string(i) + " is missing");
    for (std::uint32_t i = 0; i < w.ropes.size(); ++i)
      if (ropePool.alive(i) && !seenRope[i])
        r.bad("particle groups", "rope " + std::to_string(i) + " is missing");
  }
  closeSection();
  unlimit();

  // JOIN: the records, then one refresh realises them all (Bullet constraints or particle
  // joints, as the bodies' representations ask).
  openSection(6);
  limit();
  chimera::detail::SlotPool<JointTag> jointPool;
  r.pool(jointPool, "joint slots", kMaxOtherSlots);
  w.joints.resize(jointPool.size());
  for (std::uint32_t i = 0; i < jointPool.size(); ++i) {
    if (!jointPool.alive(i)) continue;
    r.where = "joints[" + std::to_string(i) + "]";
    detail::Joint& j = w.joints[i];
    j.def.kind = JointKind(r.enumValue("def.kind", std::uint32_t(JointKind::Hinge)));
    j.def.bodyA = r.handle<BodyTag>("def.bodyA");
    j.def.bodyB = r.handle<BodyTag>("def.bodyB");
    j.def.anchorA = r.vec("def.anchorA");
    j.def.anchorB = r.vec("def.anchorB");
    j.def.axis = r.vec("def.axis");
    j.def.limited = r.b("def.limited");
    j.def.lower = r.f32("def.lower");
    j.def.upper = r.f32("def.upper");
    j.frameA = r.quat("frameA");
    j.frameB = r.quat("frameB");
    if (!w.bodySlots.contains(j.def.bodyA)) r.bad("def.bodyA", "is not a live body");
    if (j.def.bodyB.isSet() && !w.bodySlots.contains(j.def.bodyB))
      r.bad("def.bodyB", "is not a live body");
    j.a = j.def.bodyA.index;
    j.b = j.def.bodyB.isSet() ? j.def.bodyB.index : kNone;
    if (j.a == j.b) r.bad("def.bodyB", "is body A");
    const float pi = std::numbers::pi_v<float>;
    if (j.def.lower < -pi || j.def.upper > pi || j.def.lower > j.def.upper)
      r.bad("def.lower / def.upper", "must satisfy -pi <= lower <= upper <= pi");
    if (j.def.kind == JointKind::Hinge && std::fabs(j.def.axis.norm() - 1.0f) > 1e-3f)
      r.bad("def.axis", "must be unit for a hinge");
    if (w.bodies[j.a].kinematic() && (j.b == kNone || w.bodies[j.b].kinematic()))
      r.bad("def", "a joint needs a dynamic body at one end");
    j.alive = true;
    ++w.liveJoints;
    ++w.bodies[j.a].joints;
    if (j.b != kNone) ++w.bodies[j.b].joints;
  }
  try {
    w.jointSlots.setState(jointPool.state(), "joint slots");
  } catch (const Error& e) {
    r.bad("joint slots", e.what());
  }
  closeSection();
  unlimit();

  // WRLD.
  openSection(7);
  limit();
  for (std::vector<std::uint32_t>* q : {&w.pendingSwitches, &w.pendingFractures, &w.pendingTargets,
                                        &w.loaded, &w.deferredSwitches, &w.deferredFractures}) {
    q->resize(r.count("queues", 4));
    for (std::uint32_t& i : *q) {
      i = r.u32("queues");
      if (i >= w.bodies.size())
        r.bad("queues", "body index " + std::to_string(i) + " out of range");
    }
  }
  w.roiBoxes.resize(r.count("roiBoxes", 24));
  for (Aabb& a : w.roiBoxes) {
    a.min = r.vec("roiBoxes");
    a.max = r.vec("roiBoxes");
    if (a.empty()) r.bad("roiBoxes", "a region box is empty");
  }
  const std::uint32_t spheres = r.count("roiSpheres", 16);
  w.roiCentres.resize(spheres);
  w.roiRadii.resize(spheres);
  for (std::uint32_t k = 0; k < spheres; ++k) {
    w.roiCentres[k] = r.vec("roiSpheres");
    w.roiRadii[k] = r.f32("roiSpheres");
    if (!(w.roiRadii[k] > 0.0f)) r.bad("roiSpheres", "a radius must be > 0");
  }
  w.steps = r.u64("steps");
  w.layoutChanged = r.b("layoutChanged");
  w.anyForce = r.b("anyForce");
  w.supportStamp = r.u64("supportStamp");
  w.supportStep = r.u64("supportStep");
  w.liftStamp = r.u64("liftStamp");
  w.stackStamp = r.u64("stackStamp");
  w.contactsPrev.resize(r.count("contactsPrev", 57));
  for (detail::PairContact& c : w.contactsPrev) {
    c.key = r.u64("contactsPrev.key");
    c.impulse = r.f32("contactsPrev.impulse");
    c.depth = r.f32("contactsPrev.depth");
    c.push = r.vec("contactsPrev.push");
    c.point = r.vec("contactsPrev.point");
    c.normal = r.vec("contactsPrev.normal");
    c.contacts = r.u32("contactsPrev.contacts");
    c.sensor = r.b("contactsPrev.sensor");
    const std::uint32_t a = std::uint32_t(c.key >> 32), o = std::uint32_t(c.key);
    const bool okA = a < w.bodies.size() && w.bodies[a].alive;
    const bool okO = (o & detail::kStaticBit)
                         ? (o & ~detail::kStaticBit) < w.statics.size() &&
                               w.statics[o & ~detail::kStaticBit].body != nullptr
                         : o < w.bodies.size() && w.bodies[o].alive;
    if (!okA || !okO) r.bad("contactsPrev.key", "names a body or static that is not live");
  }
  for (std::size_t k = 1; k < w.contactsPrev.size(); ++k)
    if (!(w.contactsPrev[k - 1].key < w.contactsPrev[k].key))
      r.bad("contactsPrev.key", "keys are not ascending and unique");
  w.ledgerBody.resize(r.count("ledgerBody", 8));
  for (double& e : w.ledgerBody) e = r.f64("ledgerBody");
  w.ledgerEnd = r.f64("ledgerEnd");
  w.ledgerValid = r.b("ledgerValid");
  closeSection();
  unlimit();

  // CONT: Bullet's contact cache. A collision detection pass makes the pairs and their
  // manifolds; each manifold of a pair the snapshot has gets the saved points, in the saved
  // order at the front of the dispatcher's list; the others are emptied (the next step finds
  // their contacts anew, as the original would have).
  openSection(8);
  limit();
  {
    w.world->performDiscreteCollisionDetection();
    btDispatcher& dispatcher = *w.world->getDispatcher();
    const int total = dispatcher.getNumManifolds();
    std::vector<btPersistentManifold*> order;
    std::vector<std::uint8_t> used(std::size_t(std::max(total, 0)), 0);
    const std::uint32_t n = r.count("manifolds", 20);
    for (std::uint32_t k = 0; k < n; ++k) {
      r.where = "manifolds[" + std::to_string(k) + "]";
      const std::uint64_t key0 = r.u64("body0"), key1 = r.u64("body1");
      const int points = r.i32("point count");
      if (points < 1 || points > MANIFOLD_CACHE_SIZE)
        r.bad("point count", std::to_string(points) + " is not in [1, " +
                                 std::to_string(MANIFOLD_CACHE_SIZE) + "]");
      std::vector<btManifoldPoint> saved(static_cast<std::size_t>(points));
      for (btManifoldPoint& p : saved) {
        for (btVector3* v :
             {&p.m_localPointA, &p.m_localPointB, &p.m_positionWorldOnB, &p.m_positionWorldOnA,
              &p.m_normalWorldOnB, &p.m_lateralFrictionDir1, &p.m_lateralFrictionDir2})
          *v = detail::bt(r.vec("point vectors"));
        for (float* f : {&p.m_distance1, &p.m_combinedFriction, &p.m_combinedRollingFriction,
                         &p.m_combinedSpinningFriction, &p.m_combinedRestitution,
                         &p.m_appliedImpulse, &p.m_prevRHS, &p.m_appliedImpulseLateral1,
                         &p.m_appliedImpulseLateral2, &p.m_contactMotion1, &p.m_contactMotion2,
                         &p.m_contactCFM, &p.m_contactERP, &p.m_frictionCFM})
          *f = r.f32("point scalars");
        for (int* i : {&p.m_partId0, &p.m_partId1, &p.m_index0, &p.m_index1, &p.m_contactPointFlags,
                       &p.m_lifeTime})
          *i = r.i32("point integers");
      }
      for (int m = 0; m < total; ++m) {
        btPersistentManifold* pm = dispatcher.getManifoldByIndexInternal(m);
        if (used[std::size_t(m)] || objectKey(pm->getBody0()) != key0 ||
            objectKey(pm->getBody1()) != key1)
          continue;
        used[std::size_t(m)] = 1;
        pm->clearManifold();
        for (const btManifoldPoint& p : saved) pm->addManifoldPoint(p);
        order.push_back(pm);
        break;
      }
    }
    r.where.clear();
    for (int m = 0; m < total; ++m)
      if (!used[std::size_t(m)]) {
        dispatcher.getManifoldByIndexInternal(m)->clearManifold();
        order.push_back(dispatcher.getManifoldByIndexInternal(m));
      }
    btPersistentManifold** list = dispatcher.getInternalManifoldPointer();
    for (std::size_t m = 0; m < order.size(); ++m) {
      list[m] = order[m];
      order[m]->m_index1a = int(m);
    }
  }
  closeSection();
  unlimit();
  if (r.pos != r.d.size())
    r.bad("trailing bytes", std::to_string(r.d.size() - r.pos) + " bytes after the last section");

  try {
    w.refreshJoints();
  } catch (const Error& e) {
    r.section = "JOIN";
    r.bad("joints", e.what());
  }
  for (std::uint32_t i = 0; i < w.bodies.size(); ++i)
    if (w.bodies[i].alive) {
      w.bodies[i].rigid.body->forceActivationState(activity[i].first);
      w.bodies[i].rigid.body->setDeactivationTime(activity[i].second);
    }
  // Everything parsed and validated: the fresh world becomes this one. A restore is a
  // structural change of this world (its particle storage is new): the counter advances from
  // this world's, so spans checked against it are seen to be stale.
  w.structureVersion = impl_->structureVersion + 1;
  impl_.swap(fresh->impl_);
}

}  // namespace chimera
