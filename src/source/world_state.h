// Private state of the particle world: record types and ParticleWorld::Impl with its members.
#pragma once
// Shared by the solver's source files (one per concept, see src/README.md "Files"); nothing
// outside src/source includes it. Record types live in chimera::pbd::detail.

#include <chimera/pbd/detail/slot_pool.h>
#include <chimera/pbd/detail/validate.h>
#include <chimera/pbd/particle_world.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "spatial_hash.h"

namespace chimera::pbd {

namespace detail {

// The shared input checks (chimera/pbd/detail/validate.h).
using chimera::detail::fail;
using chimera::detail::finite;
using chimera::detail::requireFinite;
using chimera::detail::requireNonNegative;
using chimera::detail::requirePositive;
using chimera::detail::str;

inline constexpr std::uint32_t kNone = ~0u;

// Step scratch that grows with what the steps need (src/README.md, "Memory"): when `v` must grow
// to hold `n`, it gets room for a quarter more, instead of the standard library's doubling (the
// growth of push_back and resize), so a settled world holds at most 1.25x the most it needed,
// and a count that creeps up by a few per step still reallocates only now and then.
template <class V>
void makeRoom(V& v, std::size_t n) {
  if (n > v.capacity()) v.reserve(n + n / 4);
}
// Arrays sized by the particle or node count, which steps do not change: exactly that, where
// resize would double.
template <class V>
void makeRoomExactly(V& v, std::size_t n) {
  if (n > v.capacity()) v.reserve(n);
}

struct Range {
  std::uint32_t first = 0, count = 0;
  std::uint32_t end() const { return first + count; }
};

struct DistanceC {
  std::uint32_t a, b;
  float rest, compliance, lambda;
  float breakForce, breakStrain;
  std::uint32_t defIndex;  // index in the group's GroupDef::distances
  DistanceKind kind;
  bool broken;
  bool simple;  // Equal and unbreakable: the fast path applies
  std::uint8_t colour;
};

// Greedy colouring of a group's distance constraints; returns the sweep order (colour by colour,
// definition order within a colour) and each constraint's colour (constraint_graph.cpp).
std::vector<std::uint32_t> colourOrder(const std::vector<DistanceDef>& defs, std::size_t n,
                                       std::vector<std::uint8_t>& colour);

struct VolumeC {
  std::uint32_t p[4];
  float rest, compliance, lambda;
};

struct AttachC {
  std::uint32_t particle;
  Vec3 target;
  float compliance, lambda;
};

struct ShapeC {
  Range members;  // into shapeIdx_ / shapeRest_
  float stiffness;
  float mass;
  Quat q;
  bool rigid;  // stiffness 1 and no pinned member: takes part in the velocity pass as a body
};

struct GeneralC {
  Range members;  // into generalIdx_
  std::function<float(std::span<const Vec3>, std::span<Vec3>)> evaluate;
  bool inequality;
  float compliance, lambda;
};

struct GroupRec {
  std::uint32_t slot;
  Range particles, distances, volumes, attachments, shapes, generals;
  Material material;
  bool collideGroups, collideColliders, collideProxies, quarantined;
  bool dead = false;  // removed; its ranges are dropped by the next compact()
  CollisionFilter filter;
  std::uint32_t owner;
  bool sensor;
};

struct ColliderRec {
  Collider collider;
  bool alive = false;
};

struct StaticCandidate {
  std::uint32_t particle, collider;
};

struct ProxyRec {
  std::vector<Collider> shapes;  // body frame
  Pose pose, posePrev;
  Vec3 v = Vec3::Zero(), omega = Vec3::Zero();
  float invMass = 0.0f, invMassBase = 0.0f;
  Vec3 invInertiaLocal = Vec3::Zero(), invInertiaBase = Vec3::Zero();
  Mat3 invInertiaWorld = Mat3::Zero();
  Vec3 vStart = Vec3::Zero(), omegaStart = Vec3::Zero();  // at the start of the sub-step
  Material material;
  CollisionFilter filter;
  std::uint32_t owner = ~0u;
  ProxyImpulse impulse;
  bool alive = false;
  bool sensor = false;
};

struct ProxyCandidate {
  std::uint32_t particle, proxy, shape;
};

struct ProxyAttachC {
  std::uint32_t particle, proxy, owner;  // owner: dense group index
  Vec3 local;
  float compliance, lambda;
};

// One end of a body joint (body_joints.cpp): the world, a group (by slot) or a proxy (by slot).
struct JointEndC {
  enum class Kind : std::uint8_t { World, Group, Proxy } kind = Kind::World;
  std::uint32_t slot = kNone;  // group or proxy slot
  Pose frame;                  // in the end's body frame (world: world coordinates)
  std::vector<Vec3> rest;      // group: particle positions in the body frame
  Quat q = Quat::Identity();   // group: the last fit's rotation (warm start)
};

struct BodyJointC {
  JointEndC a, b;
  BodyJointKind kind = BodyJointKind::Point;
  bool limited = false, alive = false;
  float lower = 0.0f, upper = 0.0f, compliance = 0.0f;
};

// An end's rigid state during a joint's projection.
struct JointBody {
  Vec3 c = Vec3::Zero();  // centre of mass (world origin for the world)
  Quat r = Quat::Identity();
  float invMass = 0.0f;
  Mat3 invInertia = Mat3::Zero();  // world frame
  // Group ends: the centre before the projection, and the translation (summed apart from c:
  // c - c0 would round to ulp(c) / h of velocity) and rotation the projection moves it by.
  Vec3 c0 = Vec3::Zero(), shift = Vec3::Zero();
  Quat turn = Quat::Identity();
};

struct ActiveContact {
  std::uint32_t a, b;  // b == kNone: a collider or a proxy
  Vec3 n;              // unit, pointing from b (or the collider) to a
  float vnBefore;      // relative normal velocity at the start of the sub-step
  float restitution;
  float kineticFriction;
  float positionImpulse;  // normal impulse of the position-level correction, pen / (h w), N s
  float normalImpulse;    // accumulated by the velocity pass, N s
  Vec3 frictionImpulse;   // accumulated by the velocity pass, N s
  std::uint32_t slot;     // candidate index: pairs, statics, proxies (for warm starting)
  std::uint32_t proxy;    // kNone, or the proxy on side b
  float depth;            // penetration when the contact was found, m
  Vec3 frictionPosition;  // impulse of the position-level static friction on a, N s
};

// One touching pair being summed over a step (WorldSettings::contactSummaries): a chain per
// group (head in Impl::summaryHead, dense index) keyed by the other side.
struct SummaryAcc {
  std::uint32_t group;  // dense
  ContactOther kind;
  std::uint32_t other;  // dense group, collider slot or proxy slot
  std::uint32_t next;   // next in the group's chain, or kNone
  float impulse, depth;
  Vec3 push, point, normal;  // push: the whole contact impulse on the group, N s
  std::uint32_t contacts, subCount, subStamp;
  bool sensor;
};

// Velocity state of a rigid cluster during the velocity pass.
// The momenta P and L are the authority, carried from sub-step to sub-step and changed only by
// impulses (gravity, and m_i (x_i - x~_i) / h for every position correction). Deriving them
// from the particles' chord velocities (x - x*) / h instead would feed the rounding of the
// positions back into the velocities (a random walk: ~1 mm of drift in 2 s of free flight)
// and lose a fraction (omega h)^2 / 6 of the spin per sub-step.
struct RigidBodyState {
  Vec3 c = Vec3::Zero(), v = Vec3::Zero(), omega = Vec3::Zero();
  Vec3 momentum = Vec3::Zero();
  Vec3 angularMomentum = Vec3::Zero();  // about c
  Mat3 inertia = Mat3::Zero(), invInertia = Mat3::Zero();
  Mat3 axes = Mat3::Identity();   // principal axes of `inertia` (columns, world frame)
  Vec3 principal = Vec3::Zero();  // principal moments, kg m^2 (0: no inertia that way)
  Vec3 vStart = Vec3::Zero(), omegaStart = Vec3::Zero();  // at the start of the sub-step
  float mass = 0.0f, invMass = 0.0f;                      // of the particles the body owns
  bool tracked = false;  // false: take P and L from the particle velocities
};

// Inverse of a symmetric positive semi-definite inertia; directions without inertia (a
// collinear cluster's axis) get none, instead of infinities. Optionally its principal axes
// (columns) and moments (0 where there is no inertia). shape_matching.cpp.
Mat3 safeInverseInertia(const Mat3& inertia, Mat3* axes = nullptr, Vec3* principal = nullptr);
// The torque-free rotation of a rigid body over h (src/README.md, "Energy"). shape_matching.cpp.
Mat3 freeRotation(const Mat3& axes, const Vec3& principal, const Vec3& angularMomentum, float h);

// The world pose of a shape posed in a body's frame.
inline Pose worldPose(const Pose& body, const Pose& local) {
  return {body.position + body.orientation * local.position, body.orientation * local.orientation};
}

}  // namespace detail

using detail::ActiveContact;
using detail::AttachC;
using detail::BodyJointC;
using detail::ColliderRec;
using detail::colourOrder;
using detail::DistanceC;
using detail::fail;
using detail::GeneralC;
using detail::GroupRec;
using detail::JointBody;
using detail::JointEndC;
using detail::kNone;
using detail::makeRoom;
using detail::makeRoomExactly;
using detail::ProxyAttachC;
using detail::ProxyCandidate;
using detail::ProxyRec;
using detail::Range;
using detail::RigidBodyState;
using detail::ShapeC;
using detail::StaticCandidate;
using detail::VolumeC;
using detail::worldPose;

struct ParticleWorld::Impl {
  WorldSettings settings;

  // Threads (src/README.md, "Threads"): the built-in pool (threads > 1) or the game's job
  // system; nullptr runs every loop in order on the caller.
  std::unique_ptr<ThreadPool> pool;
  JobSystem* userJobs = nullptr;
  JobSystem* jobs() const { return userJobs != nullptr ? userJobs : pool.get(); }
  template <class Fn>
  void parallelFor(std::uint32_t begin, std::uint32_t end, std::uint32_t grain,
                   const Fn& fn) const {
    pbd::parallelFor(jobs(), begin, end, grain, fn);
  }

  // Particles (one array per attribute).
  // corr: the sub-step's position corrections as intended (not as rounded into x); velocities
  // come from it, so rounding of the positions never turns into momentum.
  // xHome: where the particle would be without this sub-step's motion (x*, moved by the
  // velocity-free parts of contact corrections); overlaps there are old overlaps.
  std::vector<Vec3> x, xPrev, xHome, corr, v, vSub, xStart;
  // w: the inverse mass the solver uses: the defined one (baseInvMass: 1 / mass, 0 when pinned)
  // except 0 while the group is quarantined (setPositions / setVelocities restore it).
  std::vector<float> mass, w, radius;
  std::vector<std::uint32_t> owner;      // dense group index
  std::vector<std::uint32_t> rigidOf;    // shape constraint index of a rigid cluster, or kNone
  std::vector<std::uint8_t> hashActive;  // enters the spatial hash
  // Flags per particle, so that pre-stabilisation decides without reading the group's record.
  // kMayFit: its group has links, shape matching or volumes and no attachments, so
  // pre-stabilisation may fit it as a whole (preStabilizeRigidly). kPinned: defined pinned
  // (inverse mass 0; one byte for both, where a per-particle copy of the defined inverse mass
  // took four). kLoose: its group has no constraints of its own (a grain: pairs of two loose
  // particles are left to the sub-steps, preStabilize).
  static constexpr std::uint8_t kMayFit = 1, kPinned = 2, kLoose = 4;
  std::vector<std::uint8_t> particleFlags;
  // The inverse mass as defined: the same 1 / mass the group's creation computed, bit for bit.
  float baseInvMass(std::uint32_t i) const {
    return (particleFlags[i] & kPinned) != 0 ? 0.0f : 1.0f / mass[i];
  }
  std::vector<std::uint32_t> preSlots;  // pre-stabilisation: the candidate slots it sweeps
  // Found by each candidate search: every group has the same material, bit for bit (a pile of
  // one sand): the contacts read it here instead of from two group records per contact.
  bool oneMaterial = false;
  Material sharedMaterial;
  const Material& materialOf(std::uint32_t particle) const {
    return oneMaterial ? sharedMaterial : groups[owner[particle]].material;
  }

  // Constraints by type.
  std::vector<DistanceC> distances;         // each group's in its colour order
  std::vector<std::uint32_t> distanceSlot;  // group's first + definition index -> position
  // The fast sweep's constraint data, structure of arrays in sweep order (distance_solver.cpp):
  // the byte offsets of the two particles' records in `sweep` (an address without a multiply),
  // the rest length and the correction factors w_a / (w_a + w_b + alpha~)
  // and w_b / (w_a + w_b + alpha~) for the current sub-step length and inverse masses, and
  // 1 / (w_a + w_b + alpha~), which gives lambda. Four consecutive constraints are one aligned
  // 16-byte load from each array: the sweep streams them. Rebuilt when h or any inverse mass
  // changes (hotDirty), not per sub-step. The sweep only reads them; `hotLambda` is written on
  // the last sub-step of a step only (the one lambda the step reports) and copied back to the
  // constraints at the end of the step.
  std::vector<std::uint32_t> hotOffA, hotOffB;
  std::vector<float, Eigen::aligned_allocator<float>> hotRest, hotKa, hotKb, hotInvDenom;
  std::vector<float, Eigen::aligned_allocator<float>> hotLambda;
  // 32-byte aligned (std::allocator's aligned new): a record never straddles a cache line, and
  // the AVX sweep loads and stores it as one aligned vector.
  struct alignas(32) SweepParticle {
    Eigen::Vector4f x, corr;
  };
  static_assert(sizeof(SweepParticle) == 32);
  std::vector<SweepParticle> sweep;
  float hotH = -1.0f;
  bool hotDirty = true;
  bool hotGeneral = false;  // some constraint is not on the fast path (general, or broken)
  void rebuildDistanceHot(float h);
  // The sweep's schedule, rebuilt with the arrays above (distance_solver.cpp). A segment
  // [begin, end) is a span of consecutive fast-path constraints of one colour run: no two share
  // a particle, so it is projected four at a time from its start, the last < 4 one by one, with
  // no per-constraint test. A job is a span of segments; phases run one after the other, and
  // the jobs of one phase share no particle, so they may run in parallel. A large group's colour
  // run is cut into jobs of about kSweepChunk constraints; small groups go whole, many to a
  // phase. Each job starts where the one-thread sweep would be (a run start, or after a whole
  // four), so every job does exactly what that sweep does on it.
  struct SweepRange {
    std::uint32_t begin, end;
  };
  std::vector<SweepRange> sweepSegments;   // constraint spans
  std::vector<SweepRange> sweepRanges;     // jobs: spans of sweepSegments
  std::vector<std::uint32_t> sweepPhases;  // first job of each phase, and the end
  template <bool kLambda>
  void sweepRange(std::uint32_t firstSegment, std::uint32_t endSegment);
  // The same sweep in AVX encoding (three-operand, and a particle's position and correction
  // updated as one 32-byte vector), chosen at construction where the CPU has AVX (sweepAvx):
  // the same operations on the same values, so the same bits.
  template <bool kLambda>
  void sweepRangeAvx(std::uint32_t firstSegment, std::uint32_t endSegment);
  void sweepJobs(std::uint32_t firstJob, std::uint32_t endJob);
  bool sweepAvx = false;
  bool lastSubstep = true;  // solveDistances stores lambda only on a step's last sub-step
  // From a step's end the distance constraints' lambdas are hotLambda's: copied back to
  // `distances` (non-finite ones as 0, for a quarantined group's) only before the constraint
  // arrays change or are rebuilt, not at every step (a strided pass over every constraint).
  bool lambdasInHot = false;
  void syncLambdas() {
    if (!lambdasInHot) return;
    for (std::size_t k = 0; k < hotLambda.size(); ++k)
      distances[k].lambda = std::isfinite(hotLambda[k]) ? hotLambda[k] : 0.0f;
    lambdasInHot = false;
  }
  float lambdaOf(std::uint32_t k) const {
    if (!lambdasInHot) return distances[k].lambda;
    return std::isfinite(hotLambda[k]) ? hotLambda[k] : 0.0f;
  }
  std::vector<VolumeC> volumes;
  std::vector<AttachC> attachments;
  std::vector<ShapeC> shapes;
  std::vector<std::uint32_t> shapeIdx;
  std::vector<Vec3> shapeRest;
  std::vector<GeneralC> generals;
  std::vector<std::uint32_t> generalIdx;

  // Groups and handles.
  std::vector<GroupRec> groups;
  // Owner pairs that do not collide (setIgnoredPairs): min << 32 | max, sorted, unique.
  std::vector<std::uint64_t> ignoredPairs;
  bool ignored(std::uint32_t a, std::uint32_t b) const {
    if (ignoredPairs.empty() || a == ~0u || b == ~0u) return false;
    const std::uint64_t key = a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
    return std::binary_search(ignoredPairs.begin(), ignoredPairs.end(), key);
  }
  // Handles (chimera/pbd/detail/slot_pool.h): a group slot maps to its dense index; collider
  // and proxy records are indexed by slot.
  chimera::detail::SlotPool<GroupTag> groupSlots;
  std::vector<std::uint32_t> slotDense;
  std::vector<ColliderRec> colliders;
  chimera::detail::SlotPool<ColliderTag> colliderSlots;
  std::vector<ProxyRec> proxies;
  chimera::detail::SlotPool<ProxyTag> proxySlots;
  std::vector<ProxyAttachC> proxyAttachments;
  // Body joints (body_joints.cpp), indexed by slot and solved in slot order.
  std::vector<BodyJointC> joints;
  chimera::detail::SlotPool<BodyJointTag> jointSlots;
  std::size_t liveJoints = 0;
  JointBody jointBody(const JointEndC& e) const;
  void moveJointBody(const JointEndC& e, JointBody& s, const Vec3& point, const Vec3& p, float h);
  void turnJointBody(const JointEndC& e, JointBody& s, const Vec3& p, float h);
  void finishJointBody(const JointEndC& e, const JointBody& s);
  void solveBodyJoints(float h);
  void removeJointsOf(JointEndC::Kind kind, std::uint32_t slot);
  std::vector<ProxyCandidate> proxyCands;
  std::vector<Vec3> groupCentre;  // candidate search: a bounding sphere per group
  std::vector<float> groupRadius;

  // Step scratch, reused: no allocation once sizes have been seen.
  detail::SpatialHash hash;
  std::vector<detail::CandidatePair> pairs;
  // Candidate search with threads: each chunk of particles writes its own list, merged in chunk
  // order (the order of the one-thread search). Reused: no allocation once sizes were seen.
  std::vector<std::vector<detail::CandidatePair>> pairChunks;
  std::vector<StaticCandidate> statics;
  std::vector<ActiveContact> active;
  // Candidates involving a sensor (a group, collider or proxy with `sensor`): never solved,
  // tested for overlap at the end of the step (contact summaries).
  std::vector<detail::CandidatePair> sensorPairs;
  std::vector<StaticCandidate> sensorStatics;
  std::vector<ProxyCandidate> sensorProxyCands;
  std::uint32_t sensorGroups = 0;  // live groups with `sensor`
  // Contact summaries of the step (contact_summaries.cpp).
  std::vector<detail::SummaryAcc> summaryAcc;
  std::vector<std::uint32_t> summaryHead;
  std::vector<ContactSummary> summaries;
  std::uint32_t summaryStamp = 0;
  void beginSummaries();
  void addToSummary(std::uint32_t group, ContactOther kind, std::uint32_t other, float impulse,
                    const Vec3& push, float depth, const Vec3& point, const Vec3& normal,
                    bool sensor);
  void summarizeSubstep();
  void summarizeSensors();
  void finishSummaries();
  // contactCount(): contacts per dense group, counted once per version of `active` (it was a
  // pass over every contact per call, and HybridWorld asks for each body about to turn rigid).
  std::uint64_t activeVersion = 0, countedVersion = ~0ull;
  std::vector<std::uint32_t> contactsOfGroup;
  // bounds(): per dense group, valid while its stamp is positionsVersion, which advances when
  // positions change outside a group's own call (each step, setPositions) and when dense
  // indices shift (compact). HybridWorld tests every cluster's bounds at every switch.
  std::uint64_t positionsVersion = 1;
  std::vector<Aabb> boundsOfGroup;
  std::vector<std::uint64_t> boundsStamp;
  void clearActive() {
    active.clear();
    ++activeVersion;
  }
  // Active contacts grow as step scratch does (makeRoom), not by push_back's doubling.
  void pushActive(const ActiveContact& c) {
    if (active.size() == active.capacity()) makeRoom(active, active.size() + 1);
    active.push_back(c);
  }
  // Warm starting of the velocity pass: the impulses the last sub-step's contacts ended with,
  // in their order (warmPrev), and per candidate slot the index its contact had there
  // (warmIndex; any value for a slot that was not in contact: the slot stored at that index
  // tells). warmPrev is emptied by each candidate search, so nothing carries over from the
  // last step. Compact where a stamp and the impulses per candidate were 20 bytes a candidate,
  // read and written at random (a cache miss each) by every contact of every sub-step.
  struct WarmContact {
    std::uint32_t slot;
    float normal;
    Vec3 friction;
  };
  std::vector<WarmContact> warmPrev;
  std::vector<std::uint32_t> warmIndex;
  std::uint64_t guardedIslands = 0;  // islands whose restitution the guard scaled (diagnostics)
  // The velocity pass's energy guard (energy_guard.cpp): contact islands over nodes (free
  // particles, rigid clusters, proxies), and the state each node entered the pass with.
  std::vector<Vec3> contactCorr;  // the sub-step's contact corrections per particle, m
  // Per node: the union-find parent, and the node's slot (kNone: no contact touches it). The
  // nodes in contact, in the order the contacts touch them, are islandNodes; the arrays after
  // it are per slot (an island's values at its root's slot), so they are as long as the nodes
  // in contact, not as the world. contactIsland: per contact, its island's root slot.
  std::vector<std::uint32_t> islandParent, nodeSlot, contactIsland, islandNodes;
  std::vector<std::uint32_t> bodyContacts;  // velocity pass: active contacts per rigid cluster
  std::vector<std::uint8_t> islandFlag;     // per root slot: 1 = re-solve, 2 = driven (kinematic)
  std::vector<double> islandRef, islandElastic, islandA, islandB;
  std::vector<Vec3> nodeV, nodeW, nodeVe, nodeWe;  // entry and elastic velocities per slot
  std::vector<ProxyImpulse> proxyImpulseEntry, proxyImpulseElastic;
  // Pre-stabilisation: deformable groups an iteration moved (flag per dense group, and a list).
  std::vector<std::uint8_t> preMoved;
  std::vector<std::uint32_t> preMovedGroups;
  std::vector<float> contactNormalElastic;
  std::vector<Vec3> contactFrictionElastic;
  std::uint32_t nodeCount() const {
    return static_cast<std::uint32_t>(x.size() + shapes.size() + proxies.size());
  }
  std::uint32_t nodeOfParticle(std::uint32_t i) const {
    const std::uint32_t r = rigidOf[i];
    if (r != kNone && !groups[owner[i]].quarantined)
      return static_cast<std::uint32_t>(x.size()) + r;
    return i;
  }
  std::uint32_t nodeOfProxy(std::uint32_t p) const {
    return static_cast<std::uint32_t>(x.size() + shapes.size()) + p;
  }
  std::uint32_t islandRoot(std::uint32_t k) {
    while (islandParent[k] != k) k = islandParent[k] = islandParent[islandParent[k]];
    return k;
  }
  void islandsOfContacts();
  void snapshotIslands(float h);
  double nodeEnergy(std::uint32_t node) const;
  void restoreNode(std::uint32_t node, const Vec3& v, const Vec3& w);
  // Defined in energy_guard.h (a template: the velocity pass's solve is a lambda).
  template <class Solve>
  void guardIslandEnergy(Solve& solve);
  std::vector<RigidBodyState> bodies;  // parallel to shapes
  std::vector<BrokenLink> broken;
  std::vector<Vec3> genX, genGrad;
  std::vector<float> genW;
  StepReport report;
  float lastH = 1.0f / 600.0f;  // sub-step length of the last step (force estimates)

  // ---- helpers ----
  GroupRec& group(GroupHandle g) { return groups[denseOf(g)]; }
  const GroupRec& group(GroupHandle g) const { return groups[denseOf(g)]; }
  std::uint32_t denseOf(GroupHandle g) const {
    return slotDense[groupSlots.require(g, "group handle")];
  }
  GroupHandle handleOf(std::uint32_t dense) const { return groupSlots.idOf(groups[dense].slot); }
  ProxyRec& proxyRec(ProxyHandle p) {
    return const_cast<ProxyRec&>(std::as_const(*this).proxyRec(p));
  }
  const ProxyRec& proxyRec(ProxyHandle p) const {
    return proxies[proxySlots.require(p, "proxy handle")];
  }
  // Proxy velocity, generalised inverse mass and impulse at a world point.
  Vec3 proxyVelocity(const ProxyRec& pr, const Vec3& point) const {
    return pr.v + pr.omega.cross(point - pr.pose.position);
  }
  float proxyInverseMass(const ProxyRec& pr, const Vec3& point, const Vec3& n) const {
    const Vec3 rn = (point - pr.pose.position).cross(n);
    return pr.invMass + rn.dot(pr.invInertiaWorld * rn);
  }
  void proxyImpulse(ProxyRec& pr, const Vec3& point, const Vec3& j) {
    const Vec3 r = point - pr.pose.position;
    pr.v += pr.invMass * j;
    pr.omega += pr.invInertiaWorld * r.cross(j);
    pr.impulse.linear += j;
    pr.impulse.angular += r.cross(j);
    pr.impulse.angularAboutOrigin += point.cross(j);
  }
  // A position-level correction of a proxy by the positional impulse `p` (N s times h) at a
  // point: its pose moves by w p (XPBD rigid bodies, Mueller et al. 2020), and its velocities
  // by p / h, which proxyImpulse accumulates for the owner.
  void proxyCorrection(ProxyRec& pr, const Vec3& point, const Vec3& p, float h) {
    const Vec3 r = point - pr.pose.position;
    pr.pose.position += pr.invMass * p;
    const Vec3 spin = pr.invInertiaWorld * r.cross(p);
    const Quat dq(0.0f, 0.5f * spin.x(), 0.5f * spin.y(), 0.5f * spin.z());
    pr.pose.orientation.coeffs() += (dq * pr.pose.orientation).coeffs();
    pr.pose.orientation.normalize();
    proxyImpulse(pr, point, p / h);
  }
  void updateProxyInertia(ProxyRec& pr) {
    const Mat3 r = pr.pose.orientation.toRotationMatrix();
    pr.invInertiaWorld = r * pr.invInertiaLocal.asDiagonal() * r.transpose();
  }
  void solveProxyAttachments(float h);
  // Normal speeds below this count as resting (Mueller et al. 2020: 2 |g| h); the 1 mm/s floor
  // keeps rounding noise from counting as motion when there is no gravity.
  float restingSpeed(float h) const {
    return std::max(settings.restitutionThresholdFactor * settings.gravity.norm() * h, 1e-3f);
  }
  void advanceProxies(float h);
  ColliderRec& colliderRec(ColliderHandle c) {
    return colliders[colliderSlots.require(c, "collider handle")];
  }

  void validateCollider(const Collider& c) const;
  void validateGroup(const GroupDef& def) const;
  GroupHandle add(const GroupDef& def);
  void remove(GroupHandle g);
  // Removal is deferred (group_storage.cpp): remove() marks the group dead, O(1), and compact()
  // drops every dead group's ranges in one in-place pass, before the next step reads the arrays.
  // The layout it leaves is exactly the one removing each group at once would have left.
  std::uint32_t deadGroups = 0, deadParticles = 0;
  std::vector<std::uint32_t> compactShift, compactDense;  // per old dense group (scratch)
  void compact();

  void findCandidates(float dt);
  void preStabilize();
  void preStabilizeRigidly(std::uint32_t i);
  void fitGroupToStart(std::uint32_t g);
  void substep(float h, bool last);
  void predict(float h);
  void predictBody(std::uint32_t k, float h, const Vec3& dg);
  void solveDistances(float h);
  void solveVolumes(float h);
  void solveAttachments(float h);
  void solveGenerals(float h);
  void solveShapes();
  void solveShape(ShapeC& s);
  void solveContacts(float h);
  void updateVelocities(float h);
  void velocityPass(float h);
  void quarantineNonFinite();
  void measureBody(std::uint32_t k);
  bool isLiveBody(std::uint32_t k) const;
  void move(std::uint32_t i, const Vec3& d) {
    x[i] += d;
    corr[i] += d;
  }
  // A contact correction `d` of which the part `old` resolves an overlap that was already there
  // when the sub-step began: that part moves the particle without giving it velocity
  // (pre-stabilisation, Macklin et al. 2014), so overlapping starts cannot gain energy.
  void separate(std::uint32_t i, const Vec3& d, const Vec3& old) {
    x[i] += d;
    xHome[i] += old;
    corr[i] += d - old;
    contactCorr[i] += d - old;
  }
  // A contact's position-level friction correction.
  void contactMove(std::uint32_t i, const Vec3& d) {
    move(i, d);
    contactCorr[i] += d;
  }
  // The user changed the group's state: its rigid clusters re-derive L from velocities.
  void untrack(const GroupRec& g) {
    for (std::uint32_t k = g.shapes.first; k < g.shapes.end(); ++k) bodies[k].tracked = false;
  }
};

}  // namespace chimera::pbd
