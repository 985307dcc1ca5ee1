#pragma once
// Private state of HybridWorld, shared by its source files (one per concept), and their helpers.

#include <chimera/bridge/bullet_math.h>
#include <chimera/bridge/bullet_translation.h>
#include <chimera/bridge/conversion.h>
#include <chimera/bridge/fragments.h>
#include <chimera/hybrid/hybrid_world.h>
#include <chimera/hybrid/limits.h>
#include <chimera/pbd/detail/slot_pool.h>
#include <chimera/pbd/detail/validate.h>

#include "body_record.h"
#include "ccd_world.h"
#include "pair_cache.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace chimera::detail {

inline constexpr std::uint32_t kNone = ~0u;
// Steps a proxy may go without overlapping any particle group before it is removed.
inline constexpr int kProxyIdleSteps = 8;
// Steps a parked proxy (kept, far away, for reuse without allocation) lives on before it is
// removed.
inline constexpr int kProxyParkedSteps = 600;
// Where parked proxies wait: far from anything a game simulates.
inline constexpr float kParkDistance = 1e7f;

// The shared input checks (chimera/pbd/detail/validate.h) and Bullet conversions
// (chimera/bridge/bullet_math.h).
using bridge::bt;
using bridge::fromBt;

inline void validateMaterial(const Material& m, const char* what) {
  if (!std::isfinite(m.friction) || m.friction < 0.0f)
    fail(what, ".friction = ", m.friction, " must be finite and >= 0");
  if (!std::isfinite(m.restitution) || m.restitution < 0.0f || m.restitution > 1.0f)
    fail(what, ".restitution = ", m.restitution, " must be in [0, 1]");
}

inline void validatePose(const Pose& p, const char* what) {
  if (!finite(p.position))
    fail(what, ".position = (", p.position.x(), ", ", p.position.y(), ", ", p.position.z(),
         ") must be finite");
  const float n = p.orientation.norm();
  if (!std::isfinite(n) || std::fabs(n - 1.0f) > 1e-3f)
    fail(what, ".orientation has norm ", n, "; it must be a unit quaternion (within 1e-3)");
}

// Cache prefetches for the passes over every Bullet body or manifold of a step (the energy
// ledger, the quarantine check, the contact events). Bullet allocates each body and manifold on
// its own, so such a pass takes a cache miss per object; asking for the lines a few objects
// ahead hides most of them (a 10,000-body pile: these passes were ~7 % of a step, mostly misses).
// Only timing changes: a prefetch reads nothing into the program.
inline constexpr int kPrefetchAhead = 8;
inline void prefetchLines(const void* object, std::size_t bytes) {
  const char* p = static_cast<const char*>(object);
  for (std::size_t o = 0; o < bytes; o += 64) __builtin_prefetch(p + o);
}
// What the per-body passes read of a btRigidBody: its world transform (in btCollisionObject)
// and its velocities, inverse mass and inertia (the first members of btRigidBody).
inline void prefetchRigidBody(const btRigidBody* b) {
  const char* p = reinterpret_cast<const char*>(b);
  prefetchLines(p, 128);
  prefetchLines(p + sizeof(btCollisionObject), 128);
}
/// True when two boxes touch or overlap.
inline bool overlap(const Aabb& a, const Aabb& b) {
  return (a.min.array() <= b.max.array()).all() && (b.min.array() <= a.max.array()).all();
}

/// The box grown by `by` on every side.
inline Aabb inflate(Aabb a, float by) {
  a.min.array() -= by;
  a.max.array() += by;
  return a;
}

// A material as the particle world takes it. Both worlds combine two surfaces' friction and
// restitution by product (Bullet's btManifoldResult rules), so the coefficients carry over
// unchanged and every pair (particle-static, particle-rigid, particle-particle) behaves as the
// same pair of rigid bodies would.
inline pbd::Material particleMaterial(const Material& m) {
  pbd::Material p;
  p.staticFriction = m.friction;  // both sides multiply, as Bullet's do
  p.kineticFriction = m.friction;
  p.restitution = m.restitution;
  return p;
}

// Static geometry: a Bullet static body plus (for planes and boxes) a particle collider.
struct TouchProbe;  // switching.cpp

struct StaticGeometry {
  std::unique_ptr<btTriangleMesh> mesh;
  std::unique_ptr<btCollisionShape> shape;
  std::unique_ptr<btRigidBody> body;
  pbd::ColliderHandle collider;
  CollisionFilter filter;
  bool sensor = false;
  // The definition as given (snapshots rebuild the geometry from it): kind 0 plane (normal,
  // offset), 1 box (half, pose), 2 mesh (vertices, triangles).
  std::uint8_t kind = 0;
  Vec3 normal = Vec3::UnitY(), half = Vec3::Zero();
  float offset = 0.0f;
  Pose pose;
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  Material material;
};

// A touching pair of one step (contact_events.cpp): key = a's body slot << 32 | (the other
// body's slot, or kStaticBit | the static's slot).
inline constexpr std::uint32_t kStaticBit = 0x80000000u;
struct PairContact {
  std::uint64_t key;
  float impulse, depth;
  Vec3 push;           // the impulse vector on a
  Vec3 point, normal;  // normal from the other side into a
  std::uint32_t contacts;
  bool sensor;
};

// Adds a body or a static to Bullet with its filter as the broadphase proxy's group and mask:
// Bullet's own rule, (group0 & mask1) && (group1 & mask0), is CollisionFilter::collides. With
// the default filter (1, ~0) a dynamic body gets exactly what addRigidBody(body) gives it.
inline void addToBullet(btDiscreteDynamicsWorld& w, btRigidBody& b, const CollisionFilter& f) {
  w.addRigidBody(&b, int(f.layer), int(f.mask));
}

// createBody's checks of a definition (shape, mass, material, pose, velocities, limits,
// policies, motion), with `slots` body slots in use; throws chimera::Error naming the field.
void validateBodyDefinition(const BodyDef& def, std::size_t slots);

// createRope's checks of a definition, and the particle group it makes of one (ropes.cpp).
void validateRopeDefinition(const RopeDef& def);
pbd::GroupDef ropeGroupDef(const RopeDef& def);

// Key of an unordered pair of body slots in the ignore list.
inline std::uint64_t pairKey(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

// The pair filter of Bullet's broadphase: the filters' rule, never two static objects (what
// Bullet's default static mask, AllFilter ^ StaticFilter, achieves for default statics), and
// not a pair of bodies in the ignore list (body slots are the objects' user indices).
struct PairFilter : btOverlapFilterCallback {
  const std::vector<std::uint64_t>* ignored = nullptr;  // sorted pairKeys
  bool needBroadphaseCollision(btBroadphaseProxy* p0, btBroadphaseProxy* p1) const override {
    if ((p0->m_collisionFilterGroup & p1->m_collisionFilterMask) == 0 ||
        (p1->m_collisionFilterGroup & p0->m_collisionFilterMask) == 0)
      return false;
    const auto* a = static_cast<const btCollisionObject*>(p0->m_clientObject);
    const auto* b = static_cast<const btCollisionObject*>(p1->m_clientObject);
    if (a->isStaticObject() && b->isStaticObject()) return false;
    if (ignored->empty() || a->getUserIndex() < 0 || b->getUserIndex() < 0) return true;
    return !std::binary_search(
        ignored->begin(), ignored->end(),
        pairKey(std::uint32_t(a->getUserIndex()), std::uint32_t(b->getUserIndex())));
  }
};

// A joint (joints.cpp): its definition, its frames, and what realises it now: a Bullet
// constraint (both ends rigid) or a particle-world joint (either end in Particles).
struct Joint {
  JointDef def;
  std::uint32_t a = kNone, b = kNone;  // body indices (b: kNone for the world)
  // The joint frame's orientation in A's and B's body frames (B: world frame for the world).
  Quat frameA = Quat::Identity(), frameB = Quat::Identity();
  std::unique_ptr<btTypedConstraint> bullet;
  pbd::BodyJointHandle particle;
  bool pinA = false, pinB = false;  // holds a proxy pin on A / B (ProxyLink::jointPins)
  Representation repA = Representation::Rigid, repB = Representation::Rigid;  // when realised
  bool inParticles = false;  // realised in the particle world
  bool realized = false;
  bool alive = false;
};

struct Rope {
  pbd::GroupHandle group;
  std::uint32_t startBody = kNone, endBody = kNone;
  RopeDef def;  // as created (snapshots rebuild the rope's group and pins from it)
};

}  // namespace chimera::detail

namespace chimera {

struct HybridWorld::Impl {
  explicit Impl(const HybridSettings& s);
  ~Impl();

  HybridSettings settings;
  // Bullet, in construction order (destroyed in reverse, after the bodies leave the world).
  std::unique_ptr<btDefaultCollisionConfiguration> config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  // The broadphase's pair cache: Bullet's, with per-proxy pair lists (pair_cache.h).
  std::unique_ptr<detail::ProxyPairCache> pairCache;
  std::unique_ptr<btBroadphaseInterface> broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  detail::PairFilter pairFilter;
  // Body pairs whose contacts are ignored (ignoreCollision): sorted pairKeys of body slots,
  // mirrored into the particle world's owner pairs (a body's group and proxy have its slot as
  // owner).
  std::vector<std::uint64_t> ignoredPairs;
  void pushIgnoredPairs();
  pbd::ParticleWorld particles;

  // Records indexed by slot; the pools hold generations and free lists.
  std::vector<detail::StaticGeometry> statics;
  chimera::detail::SlotPool<StaticTag> staticSlots;
  std::vector<detail::Body> bodies;
  chimera::detail::SlotPool<BodyTag> bodySlots;
  std::size_t liveBodies = 0;
  // Energy ledger (energy_ledger.cpp): per-body energy at the last sample (index = body,
  // then ropes after the bodies), and the total at the end of the last step.
  std::vector<double> ledgerBody;
  double ledgerEnd = 0.0;
  bool ledgerValid = false;
  double bodyEnergy(std::uint32_t k) const;
  double ropeEnergy(std::uint32_t r) const;
  double groupEnergy(pbd::GroupHandle g) const;
  // Samples the world's energy; returns the total, and when `stage` is set attributes each
  // body's rise since the previous sample to it.
  double ledgerSample(const char* stage);
  // The sample after stage 1, given the one before it: O(switched bodies) in a step of switches
  // only, a full sample otherwise.
  double ledgerCommands(double before);
  std::size_t ledgerLayout = 0;              // bodies.size() at the last full sample
  std::vector<std::uint32_t> ledgerChanged;  // ledgerCommands' scratch
  std::vector<detail::Joint> joints;         // by slot; a removed joint is not alive
  chimera::detail::SlotPool<JointTag> jointSlots;
  std::size_t liveJoints = 0;
  // ---- joints (joints.cpp) ----
  void realizeJoint(detail::Joint& j, bool inParticles);
  void unrealizeJoint(detail::Joint& j);
  // After switches, additions and removals: every joint of a jointed group of bodies (joined
  // through joints) with a body in Particles is a particle-world joint, the others Bullet
  // constraints; joints whose realisation or ends changed are rebuilt.
  void refreshJoints();
  std::vector<std::uint32_t> jointRoot;      // union-find over body indices (refreshJoints)
  std::vector<std::uint8_t> jointParticles;  // per root: the group has a body in Particles
  void removeJointsOf(std::uint32_t body);
  std::vector<detail::Rope> ropes;  // a destroyed rope has no group
  chimera::detail::SlotPool<RopeTag> ropeSlots;
  std::uint32_t ropeIndex(RopeId id) const { return ropeSlots.require(id, "RopeId"); }
  // Cluster templates shared by every body with the same shape, mass properties and settings,
  // keyed by their serialised bytes (an ordered map: iteration order is deterministic).
  std::map<std::string, std::shared_ptr<const bridge::ClusterTemplate>> templates;

  // Queues of the next step's stage 1 (body indices; sorted before use).
  std::vector<std::uint32_t> pendingSwitches;
  std::vector<std::uint32_t> pendingFractures;
  // Work left over by the per-step budgets (HybridSettings::maxSwitchesPerStep and
  // maxFracturesPerStep), in order: applied before the pending queues in the next step.
  std::vector<std::uint32_t> deferredSwitches;
  std::vector<std::uint32_t> deferredFractures;
  std::vector<std::uint32_t> workQueue;  // stage 1 scratch: deferred then pending
  // Debris (ClusterSettings::smallFragments = Debris): groups, oldest first, and the step at
  // which each is removed.
  std::vector<pbd::GroupHandle> debrisGroups;
  std::vector<std::uint64_t> debrisExpiry;
  // Per debris group: what its definition had besides the particles (snapshots rebuild it).
  struct DebrisLook {
    pbd::Material material;
    CollisionFilter filter;
    bool sensor = false;
  };
  std::vector<DebrisLook> debrisLook;
  std::uint32_t debrisParticles = 0;
  void removeExpiredDebris();
  std::vector<std::uint32_t> pendingTargets;  // kinematic bodies with a target for stage 2

  // Regions of interest.
  std::vector<Aabb> roiBoxes;
  std::vector<Vec3> roiCentres;
  std::vector<float> roiRadii;

  // Step scratch and report, reused (no allocation in steady state).
  std::vector<std::uint32_t> particleBodies;  // indices of bodies in Particles, ascending
  std::vector<Aabb> groupBounds;              // parallel to particleBodies then ropes
  std::vector<float> groupMass;               // parallel to groupBounds
  std::vector<Vec3> groupCentre;              // parallel to groupBounds
  // A group was added or removed since the last step (the particle world's contact counts no
  // longer describe it).
  bool layoutChanged = false;
  // HybridWorld::structureVersion(): advanced by every structural change (creations,
  // destructions, switches, fractures), so spans into the particle storage can be checked.
  std::uint64_t structureVersion = 0;
  std::size_t proxyCount = 0;  // bodies with a proxy (active or parked)
  std::uint64_t supportStamp = 0, supportStep = 0;
  std::vector<std::uint32_t> scratch;
  std::vector<std::uint32_t> proxied;  // bodies whose proxy took part in this step
  // Write-back: the lift (m, along up) of each body that took its proxy's end pose this step,
  // and the bodies stacked on them that are carried by the same lift (carryStack).
  std::vector<std::pair<std::uint32_t, float>> lifted;
  std::uint64_t liftStamp = 0;
  std::vector<std::uint32_t> loaded;
  // Gather: bodies resting on a proxied body that is not held up, as (root, member) pairs.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> stacked;
  std::uint64_t stackStamp = 0;  // bodies with a deferred load (ProxyLink::deferredImpulse)
  bool anyForce = false;
  // Live bodies with these policies (their stages are skipped when none has them).
  std::size_t impactBodies = 0, roiBodies = 0;
  std::vector<std::pair<float, std::uint32_t>> ranking;
  std::vector<SwitchEvent> switchEvents;
  std::vector<FractureEvent> fractureEvents;
  std::vector<BodyId> quarantined;
  std::vector<RopeId> quarantinedRopes;
  HybridStepReport report;
  const pbd::StepReport* particleReport = nullptr;  // this step's, or null
  std::uint64_t steps = 0;

  // ---- the body table (bodies.cpp) ----
  std::uint32_t indexOf(BodyId id) const;
  detail::Body& body(BodyId id) { return bodies[indexOf(id)]; }
  const detail::Body& body(BodyId id) const { return bodies[indexOf(id)]; }
  BodyId idOf(std::uint32_t index) const { return bodySlots.idOf(index); }
  std::uint32_t allocateSlot();
  void releaseSlot(std::uint32_t index);
  void countPolicies(const detail::Body& b, int sign);
  void insertParticleBody(std::uint32_t index);
  void eraseParticleBody(std::uint32_t index);

  // ---- static geometry (static_geometry.cpp) ----
  StaticId addStatic(std::unique_ptr<btCollisionShape> shape, std::unique_ptr<btTriangleMesh> mesh,
                     const btTransform& pose, const Material& m, const pbd::Collider* collider,
                     const CollisionFilter& filter, bool sensor);
  // The static slot of each particle-world collider (by collider slot; kNone: none).
  std::vector<std::uint32_t> colliderStatic;

  // ---- contact events (contact_events.cpp) ----
  std::vector<detail::PairContact> contactsNow, contactsPrev;
  std::vector<ContactEvent> contactEvents;
  void addPairContact(std::uint32_t a, std::uint32_t other, const detail::PairContact& c);
  void gatherContacts();
  // Drops the previous step's pairs of a body slot (kNone: none) or a static slot.
  void forgetContacts(std::uint32_t body, std::uint32_t staticSlot);

  // ---- the template cache (template_cache.cpp) ----
  std::shared_ptr<const bridge::ClusterTemplate> clusterFor(const BodyDef& def,
                                                            const Vec3& inertia);

  // ---- queries and actions (queries.cpp, actions.cpp) ----
  Vec3 particleAngularVelocity(const detail::Body& b) const;
  void applyParticleImpulse(detail::Body& b, const Vec3& linear, const Vec3& angular);
  void checkSpeedLimits(const detail::Body& b, const Vec3& linear, const Vec3& angular,
                        const char* call) const;
  void applyRigidForces();
  void applyParticleForces();

  // ---- switching, stage 1 (switching.cpp) ----
  void stageCommands();
  void queueSwitch(std::uint32_t index, Representation to, SwitchCause cause);
  // Runs `probe` (switching.cpp) over the body's contact candidates, stopping once touching
  // (untilTouching) or once a contact at distance <= 0 is found.
  void probeContacts(btRigidBody& body, std::uint32_t self, detail::TouchProbe& probe,
                     bool untilTouching) const;
  mutable std::vector<const btCollisionObject*> probeCandidates;  // probeContacts' scratch
  bool rigidTouching(btRigidBody& body, std::uint32_t self) const;
  void closeGap(btRigidBody& body, std::uint32_t self) const;
  bool boundsTouchParticles(const Aabb& box, std::uint32_t self) const;
  float deepestCoveredParticle(const bridge::ShapeDesc& shape, const Pose& pose, const Aabb& box,
                               pbd::GroupHandle self) const;
  bool toParticles(std::uint32_t index, SwitchCause cause);
  bool toRigid(std::uint32_t index, SwitchCause cause);
  void fracture(std::uint32_t index);
  // A hull fragment that would cover another body's particles collides as its particles'
  // spheres instead (switching.cpp).
  void keepHullClear(bridge::Fragment& f, std::span<const Vec3> x, float radius,
                     pbd::GroupHandle self) const;
  // A particle body with a broken link (switching.cpp).
  bool cracked(const detail::Body& b) const;
  // A cracked body or a distance network of hard links: a shape away from its template is
  // damage or slack, not elastic, and it turns rigid in the shape it has (switching.cpp).
  bool keepsItsShape(const detail::Body& b) const;
  // Before a cracked body turns rigid: its template and rigid shape become the solid its
  // particles form now, when they still hold together (switching.cpp).
  enum class Reshape : std::uint8_t { Reshaped, Apart, Unchanged };
  Reshape reshapeCracked(std::uint32_t index);

  // ---- coupling, stages 3 and 5 (coupling.cpp) ----
  void stageGather();
  void stageWriteBack();
  void removeProxy(detail::Body& b);
  void parkProxy(detail::Body& b);
  bool supportedBody(std::uint32_t index);
  void carryStack();
  void stackOnProxies();
  pbd::ProxyHandle ensureProxy(detail::Body& b);
  void refreshProxy(detail::Body& b, float dt);

  // ---- policies, stage 6 (policies.cpp) ----
  void stagePolicies();
  void policyImpact();
  void policyRest();
  void policyRegions();
  void policyBudget();

  // ---- stages 2, 4 and 7 (step.cpp, quarantine.cpp) ----
  void stageRigidStep();
  void stageParticleStep();
  void stageReport();
  void quarantineRigid();
};

}  // namespace chimera
