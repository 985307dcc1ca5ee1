// The XPBD particle world.
//
// Design. Particles live in flat arrays, one per attribute, and each group owns a contiguous
// range of them; constraints live in arrays by type, each group owning a contiguous range too,
// in group creation order. Removing a group erases its ranges and shifts the indices of the
// groups after it, so sweeps stay sequential and the order of every loop depends only on the
// order of the user's calls: the solver is deterministic by construction.
//
// A step of length dt:
//   1. find contact candidates once (spatial hash for particle pairs, all colliders for
//      particles), with a margin of |v| dt so they stay valid for the whole step;
//   2. pre-stabilise: push initial overlaps apart moving x only, so no velocity is created
//      (Macklin et al. 2014, section 4.1) and overlapping input cannot gain energy;
//   3. n sub-steps of one iteration each (Macklin et al. 2019):
//      predict x += h v + h^2 g / 2 (exact for constant acceleration, so free flight follows the
//      analytic parabola); internal constraints (XPBD); shape matching; contacts with
//      position-level friction; v = (x - x*) / h + h g / 2; velocity pass;
//   4. check every group for non-finite values and quarantine the ones that have them.
//
// The velocity pass (Mueller et al. 2020) sets the normal velocity of each contact to -e times
// its value at the start of the sub-step (0 below a threshold, so resting contacts stay quiet).
// Rigid clusters (shape matching with stiffness 1) take part as rigid bodies: their particle
// velocities are projected onto the rigid field V + omega x r (which keeps linear and angular
// momentum) and contact impulses act on V and omega through the generalised inverse mass
// 1/M + (r x n)^T I^-1 (r x n). A bounce then turns the whole cluster around, as a rigid body
// would, instead of only the particles that touch the ground.
#include <chimera/pbd/particle_world.h>

#include <Eigen/Eigenvalues>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>
#include <utility>

#include "spatial_hash.h"
#include "validate.h"

namespace chimera::pbd {

using detail::fail;
using detail::requireFinite;
using detail::requireNonNegative;
using detail::requirePositive;

namespace {

constexpr std::uint32_t kNone = ~0u;
// Sweeps of the velocity pass (alternating direction, warm-started), until no contact's
// velocity changes by more than kVelocityTolerance in a sweep. Resting contacts, warm-started,
// settle in a few; an impact of a rigid cluster on many coplanar contacts takes ~30 (each
// impulse at a corner mostly spins the body, which the next contact undoes). Contacts between
// free particles have no such coupling: they take part in the first kMinVelocityIterations
// sweeps only, so a granular pile does not pay for the rigid bodies' convergence.
constexpr int kMinVelocityIterations = 2;
constexpr int kMaxVelocityIterations = 32;
constexpr float kVelocityTolerance = 1e-3f;  // m/s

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

// Greedy colouring of a group's distance constraints (in definition order, so deterministic):
// each constraint takes the lowest colour not used by a constraint already sharing one of its
// particles. Returns the sweep order: colour by colour, definition order within a colour.
// Sweeping colour by colour instead of particle by particle matters twice: a particle-ordered
// Gauss-Seidel sweep of one iteration per sub-step is unstable on stiff 3D lattices (its
// consecutive projections of one particle's links amplify under sub-stepping), and
// consecutive constraints of one colour share no particle, so their projections do not wait on
// each other.
std::vector<std::uint32_t> colourOrder(const std::vector<DistanceDef>& defs, std::size_t n,
                                       std::vector<std::uint8_t>& colour) {
  std::vector<std::uint64_t> used(n, 0);
  colour.assign(defs.size(), 0);
  std::uint32_t count[65] = {};
  for (std::size_t k = 0; k < defs.size(); ++k) {
    const std::uint64_t busy = used[defs[k].a] | used[defs[k].b];
    const int c = busy == ~std::uint64_t{0} ? 64 : std::countr_one(busy);
    if (c < 64) {
      used[defs[k].a] |= std::uint64_t{1} << c;
      used[defs[k].b] |= std::uint64_t{1} << c;
    }
    colour[k] = static_cast<std::uint8_t>(c);
    ++count[c];
  }
  std::uint32_t start[65];
  std::uint32_t sum = 0;
  for (int c = 0; c < 65; ++c) {
    start[c] = sum;
    sum += count[c];
  }
  std::vector<std::uint32_t> order(defs.size());
  for (std::size_t k = 0; k < defs.size(); ++k)
    order[start[colour[k]]++] = static_cast<std::uint32_t>(k);
  return order;
}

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
  bool collideGroups, collideColliders, quarantined;
};

struct Slot {
  std::uint32_t generation = 0;
  std::uint32_t dense = kNone;
};

struct ColliderRec {
  Collider collider;
  std::uint32_t generation = 0;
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
  ProxyImpulse impulse;
  std::uint32_t generation = 0;
  bool alive = false;
};

struct ProxyCandidate {
  std::uint32_t particle, proxy, shape;
};

struct ProxyAttachC {
  std::uint32_t particle, proxy, owner;  // owner: dense group index
  Vec3 local;
  float compliance, lambda;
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

// Materials combine as in Bullet (btManifoldResult): friction and restitution multiply,
// friction clamped to 10. The same pair then behaves the same in both representations.
float combineFriction(float a, float b) {
  return std::min(a * b, 10.0f);
}

// The world pose of a shape posed in a body's frame.
Pose worldPose(const Pose& body, const Pose& local) {
  return {body.position + body.orientation * local.position, body.orientation * local.orientation};
}
float combineRestitution(float a, float b) {
  return a * b;
}

// Inverse of a symmetric positive semi-definite inertia; directions without inertia (a
// collinear cluster's axis) get none, instead of infinities.
Mat3 safeInverseInertia(const Mat3& inertia, Mat3* axes = nullptr, Vec3* principal = nullptr) {
  Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  const Vec3 ev = eig.eigenvalues();
  const float cutoff = std::max(ev.maxCoeff(), 0.0f) * 1e-6f;
  Vec3 inv = Vec3::Zero();
  for (int k = 0; k < 3; ++k) inv[k] = ev[k] > cutoff && ev[k] > 0.0f ? 1.0f / ev[k] : 0.0f;
  if (axes) *axes = eig.eigenvectors();
  if (principal)
    for (int k = 0; k < 3; ++k) (*principal)[k] = inv[k] > 0.0f ? ev[k] : 0.0f;
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

// The rotation of a free rigid body over h, by the symmetric splitting of its kinetic energy
// H = sum_k (a_k . L)^2 / (2 I_k) into its three principal terms (Dullweber, Leimkuhler and
// McLachlan, J. Chem. Phys. 107, 1997): each term's flow is an exact rotation about its own
// principal axis a_k by h (a_k . L) / I_k, which keeps a_k and L; composed as
// 1(h/2) 2(h/2) 3(h) 2(h/2) 1(h/2). L is kept exactly and the energy error stays bounded
// (no drift), where a rotation by I^-1 L h (explicit in the gyroscopic term) drifts toward the
// axis of least inertia. Axes without inertia (a collinear cluster's) do not turn.
Mat3 freeRotation(const Mat3& axes, const Vec3& principal, const Vec3& angularMomentum, float h) {
  Mat3 a = axes, q = Mat3::Identity();
  auto flow = [&](int k, float tau) {
    if (principal[k] <= 0.0f) return;
    const float angle = tau * a.col(k).dot(angularMomentum) / principal[k];
    if (angle == 0.0f) return;
    const Mat3 r(Eigen::AngleAxisf(angle, a.col(k).normalized()));
    a = r * a;
    q = r * q;
  };
  flow(0, 0.5f * h);
  flow(1, 0.5f * h);
  flow(2, h);
  flow(1, 0.5f * h);
  flow(0, 0.5f * h);
  return q;
}

template <class T>
void eraseRange(std::vector<T>& v, Range r) {
  v.erase(v.begin() + r.first, v.begin() + r.end());
}

}  // namespace

struct ParticleWorld::Impl {
  WorldSettings settings;

  // Particles (one array per attribute).
  // corr: the sub-step's position corrections as intended (not as rounded into x); velocities
  // come from it, so rounding of the positions never turns into momentum.
  // xHome: where the particle would be without this sub-step's motion (x*, moved by the
  // velocity-free parts of contact corrections); overlaps there are old overlaps.
  std::vector<Vec3> x, xPrev, xHome, corr, v, vSub, xStart, vStart;
  std::vector<float> mass, invMass, w, radius;
  std::vector<std::uint32_t> owner;      // dense group index
  std::vector<std::uint32_t> rigidOf;    // shape constraint index of a rigid cluster, or kNone
  std::vector<std::uint8_t> hashActive;  // enters the spatial hash

  // Constraints by type.
  std::vector<DistanceC> distances;         // each group's in its colour order
  std::vector<std::uint32_t> distanceSlot;  // group's first + definition index -> position
  // The fast path's per-constraint factors for the current sub-step length and inverse masses:
  // corrections w_a / (w_a + w_b + alpha~) and the same for b, and 1 / (w_a + w_b + alpha~).
  // Rebuilt when h or any inverse mass changes (hotDirty), not per sub-step.
  // One cache-friendly 32-byte record per constraint, all the sweep reads. `lambda` is copied
  // back to the constraint at the end of the step.
  struct DistanceHot {
    std::uint32_t a, b;
    float rest, ka, kb, invDenom, lambda;
    std::uint32_t fast;  // bit 0: simple and not broken; bit 1: first of its colour run
  };
  static_assert(sizeof(DistanceHot) == 32);
  std::vector<DistanceHot> distanceHot;
  struct SweepParticle {
    Eigen::Vector4f x, corr;
  };
  std::vector<SweepParticle, Eigen::aligned_allocator<SweepParticle>> sweep;
#if defined(__SSE2__)
  [[gnu::always_inline]] static inline void projectFour(SweepParticle* ps, DistanceHot* hk);
#endif
  float hotH = -1.0f;
  bool hotDirty = true;
  void rebuildDistanceHot(float h);
  std::vector<VolumeC> volumes;
  std::vector<AttachC> attachments;
  std::vector<ShapeC> shapes;
  std::vector<std::uint32_t> shapeIdx;
  std::vector<Vec3> shapeRest;
  std::vector<GeneralC> generals;
  std::vector<std::uint32_t> generalIdx;

  // Groups and handles.
  std::vector<GroupRec> groups;
  std::vector<Slot> slots;
  std::vector<std::uint32_t> freeSlots;
  std::vector<ColliderRec> colliders;
  std::vector<std::uint32_t> freeColliders;
  std::vector<ProxyRec> proxies;
  std::vector<std::uint32_t> freeProxies;
  std::vector<ProxyAttachC> proxyAttachments;
  std::vector<ProxyCandidate> proxyCands;
  std::vector<Vec3> groupCentre;  // candidate search: a bounding sphere per group
  std::vector<float> groupRadius;

  // Step scratch, reused: no allocation once sizes have been seen.
  detail::SpatialHash hash;
  std::vector<detail::CandidatePair> pairs;
  std::vector<StaticCandidate> statics;
  std::vector<ActiveContact> active;
  // Warm starting of the velocity pass: the impulses each candidate contact ended the last
  // sub-step with, valid when its stamp is the previous sub-step's number.
  std::vector<float> warmNormal;
  std::vector<Vec3> warmFriction;
  std::vector<std::uint32_t> warmStamp;
  std::uint32_t substepCount = 0;
  std::uint64_t guardedIslands = 0;    // islands whose restitution the guard scaled (diagnostics)
  std::vector<RigidBodyState> bodies;  // parallel to shapes
  // The velocity pass's energy guard (guardIslandEnergy): contact islands over nodes (free
  // particles, rigid clusters, proxies), and the state each node entered the pass with.
  std::vector<Vec3> contactCorr;  // the sub-step's contact corrections per particle, m
  std::vector<std::uint32_t> islandParent, contactIsland, islandNodes;
  std::vector<std::uint8_t> islandFlag;  // per root node: 1 = re-solve, 2 = driven (kinematic)
  std::vector<double> islandRef, islandElastic, islandA, islandB;
  std::vector<Vec3> nodeV, nodeW, nodeVe, nodeWe;  // entry and elastic velocities per node
  std::vector<ProxyImpulse> proxyImpulseEntry, proxyImpulseElastic;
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
  template <class Solve>
  void guardIslandEnergy(Solve& solve);
  std::vector<BrokenLink> broken;
  std::vector<Vec3> genX, genGrad;
  std::vector<float> genW;
  StepReport report;
  float lastH = 1.0f / 600.0f;  // sub-step length of the last step (force estimates)

  // ---- helpers ----
  GroupRec& group(GroupHandle g) {
    return groups[denseOf(g)];
  }
  const GroupRec& group(GroupHandle g) const {
    return groups[denseOf(g)];
  }
  std::uint32_t denseOf(GroupHandle g) const {
    if (g.index >= slots.size() || slots[g.index].dense == kNone ||
        slots[g.index].generation != g.generation)
      fail("group handle (index ", g.index, ", generation ", g.generation, ") is unknown or stale");
    return slots[g.index].dense;
  }
  GroupHandle handleOf(std::uint32_t dense) const {
    const std::uint32_t s = groups[dense].slot;
    return {s, slots[s].generation};
  }
  ProxyRec& proxyRec(ProxyHandle p) {
    return const_cast<ProxyRec&>(std::as_const(*this).proxyRec(p));
  }
  const ProxyRec& proxyRec(ProxyHandle p) const {
    if (p.index >= proxies.size() || !proxies[p.index].alive ||
        proxies[p.index].generation != p.generation)
      fail("proxy handle (index ", p.index, ", generation ", p.generation, ") is unknown or stale");
    return proxies[p.index];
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
    if (c.index >= colliders.size() || !colliders[c.index].alive ||
        colliders[c.index].generation != c.generation)
      fail("collider handle (index ", c.index, ", generation ", c.generation,
           ") is unknown or stale");
    return colliders[c.index];
  }

  void validateCollider(const Collider& c) const;
  void validateGroup(const GroupDef& def) const;
  GroupHandle add(const GroupDef& def);
  void remove(GroupHandle g);

  void findCandidates(float dt);
  void preStabilize();
  void substep(float h);
  void predict(float h);
  void solveDistances(float h);
  void solveVolumes(float h);
  void solveAttachments(float h);
  void solveGenerals(float h);
  void solveShapes();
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

// ---------------------------------------------------------------------------------------------
// Validation and structure

void ParticleWorld::Impl::validateCollider(const Collider& c) const {
  requireFinite("collider.pose.position", c.pose.position);
  if (!c.pose.orientation.coeffs().allFinite() || c.pose.orientation.norm() < 1e-6f)
    fail("collider.pose.orientation must be a finite non-zero quaternion, got ",
         detail::str(c.pose.orientation.vec()), " w ", c.pose.orientation.w());
  requireNonNegative("collider.material.staticFriction", c.material.staticFriction);
  requireNonNegative("collider.material.kineticFriction", c.material.kineticFriction);
  if (!(c.material.restitution >= 0.0f && c.material.restitution <= 1.0f))
    fail("collider.material.restitution must be in [0, 1], got ", c.material.restitution);
  switch (c.type) {
    case ColliderType::Plane:
      requireFinite("collider.normal", c.normal);
      if (c.normal.norm() < 1e-6f)
        fail("collider.normal must be non-zero, got ", detail::str(c.normal));
      requireFinite("collider.offset", c.offset);
      break;
    case ColliderType::Box:
      for (int k = 0; k < 3; ++k) requirePositive("collider.halfExtents", c.halfExtents[k]);
      break;
    case ColliderType::Sphere:
      requirePositive("collider.radius", c.radius);
      break;
    case ColliderType::Capsule:
      requirePositive("collider.radius", c.radius);
      requireNonNegative("collider.halfHeight", c.halfHeight);
      break;
    case ColliderType::Cylinder:
    case ColliderType::Cone:
      requirePositive("collider.radius", c.radius);
      requirePositive("collider.halfHeight", c.halfHeight);
      break;
    case ColliderType::TriangleMesh:
      if (!c.mesh) fail("collider.mesh must be set for a triangle mesh");
      break;
    case ColliderType::ConvexHull:
      if (c.planes.size() < 4)
        fail("collider.planes: a convex hull needs at least 4 planes, got ", c.planes.size());
      for (std::size_t k = 0; k < c.planes.size(); ++k) {
        if (!c.planes[k].allFinite() || c.planes[k].head<3>().norm() < 1e-6f)
          fail("collider.planes[", k, "] must be finite with a non-zero normal");
      }
      break;
  }
}

void ParticleWorld::Impl::validateGroup(const GroupDef& def) const {
  const std::size_t n = def.particles.size();
  if (n == 0) fail("GroupDef.particles must not be empty");
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleDef& p = def.particles[i];
    const std::string f = "GroupDef.particles[" + std::to_string(i) + "]";
    requireFinite(f + ".position", p.position);
    requireFinite(f + ".velocity", p.velocity);
    requirePositive(f + ".mass", p.mass);
    requirePositive(f + ".radius", p.radius);
  }
  requireNonNegative("GroupDef.material.staticFriction", def.material.staticFriction);
  requireNonNegative("GroupDef.material.kineticFriction", def.material.kineticFriction);
  if (!(def.material.restitution >= 0.0f && def.material.restitution <= 1.0f))
    fail("GroupDef.material.restitution must be in [0, 1], got ", def.material.restitution);
  auto index = [n](const std::string& f, std::uint32_t i) {
    if (i >= n) fail(f, " = ", i, " is out of range (the group has ", n, " particles)");
  };
  for (std::size_t k = 0; k < def.distances.size(); ++k) {
    const DistanceDef& d = def.distances[k];
    const std::string f = "GroupDef.distances[" + std::to_string(k) + "]";
    index(f + ".a", d.a);
    index(f + ".b", d.b);
    if (d.a == d.b) fail(f, " joins particle ", d.a, " to itself");
    const float len = (def.particles[d.a].position - def.particles[d.b].position).norm();
    if (d.restLength < 0.0f && !(len > 0.0f))
      fail(f, " joins coincident particles ", d.a, " and ", d.b,
           " and takes its rest length from them");
    requireFinite(f + ".restLength", d.restLength);
    requireNonNegative(f + ".compliance", d.compliance);
    if (!(d.breakForce > 0.0f))
      fail(f, ".breakForce must be > 0 (or infinity), got ", d.breakForce);
    if (!(d.breakStrain > 0.0f))
      fail(f, ".breakStrain must be > 0 (or infinity), got ", d.breakStrain);
    if (d.restLength >= 0.0f && d.restLength == 0.0f && std::isfinite(d.breakStrain))
      fail(f, ".breakStrain needs a rest length > 0, got restLength 0");
  }
  for (std::size_t k = 0; k < def.shapeMatches.size(); ++k) {
    const ShapeMatchDef& s = def.shapeMatches[k];
    const std::string f = "GroupDef.shapeMatches[" + std::to_string(k) + "]";
    if (!(s.stiffness > 0.0f && s.stiffness <= 1.0f))
      fail(f, ".stiffness must be in (0, 1], got ", s.stiffness);
    std::vector<std::uint32_t> members = s.particles;
    if (members.empty()) {
      members.resize(n);
      std::iota(members.begin(), members.end(), 0u);
    }
    if (members.size() < 2) fail(f, " needs at least 2 particles, got ", members.size());
    for (std::size_t j = 0; j < members.size(); ++j)
      index(f + ".particles[" + std::to_string(j) + "]", members[j]);
    std::vector<std::uint32_t> sorted = members;
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
      fail(f, ".particles lists a particle twice");
    const Vec3 p0 = def.particles[members[0]].position;
    bool spread = false;
    for (std::uint32_t m : members) spread = spread || def.particles[m].position != p0;
    if (!spread) fail(f, " has all its particles coincident: no rest shape to match");
  }
  for (std::size_t k = 0; k < def.volumes.size(); ++k) {
    const VolumeDef& vd = def.volumes[k];
    const std::string f = "GroupDef.volumes[" + std::to_string(k) + "]";
    for (int j = 0; j < 4; ++j) index(f + ".p[" + std::to_string(j) + "]", vd.p[j]);
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        if (vd.p[a] == vd.p[b]) fail(f, " uses particle ", vd.p[a], " twice");
    if (std::isnan(vd.restVolume)) {
      const float vol =
          tetraVolume(def.particles[vd.p[0]].position, def.particles[vd.p[1]].position,
                      def.particles[vd.p[2]].position, def.particles[vd.p[3]].position);
      if (!(std::fabs(vol) > 0.0f)) fail(f, " is a degenerate (flat) tetrahedron: volume ", vol);
    } else {
      requireFinite(f + ".restVolume", vd.restVolume);
    }
    requireNonNegative(f + ".compliance", vd.compliance);
  }
  for (std::size_t k = 0; k < def.attachments.size(); ++k) {
    const AttachmentDef& a = def.attachments[k];
    const std::string f = "GroupDef.attachments[" + std::to_string(k) + "]";
    index(f + ".particle", a.particle);
    requireFinite(f + ".target", a.target);
    requireNonNegative(f + ".compliance", a.compliance);
  }
  for (std::size_t k = 0; k < def.generals.size(); ++k) {
    const GeneralDef& gd = def.generals[k];
    const std::string f = "GroupDef.generals[" + std::to_string(k) + "]";
    if (gd.particles.empty()) fail(f, ".particles must not be empty");
    for (std::size_t j = 0; j < gd.particles.size(); ++j)
      index(f + ".particles[" + std::to_string(j) + "]", gd.particles[j]);
    if (!gd.evaluate) fail(f, ".evaluate must be set");
    requireNonNegative(f + ".compliance", gd.compliance);
  }
}

GroupHandle ParticleWorld::Impl::add(const GroupDef& def) {
  validateGroup(def);  // throws before anything changes
  active.clear();      // the last sub-step's contacts refer to the old layout

  const std::uint32_t dense = static_cast<std::uint32_t>(groups.size());
  const std::uint32_t base = static_cast<std::uint32_t>(x.size());
  const std::uint32_t n = static_cast<std::uint32_t>(def.particles.size());

  GroupRec rec;
  rec.particles = {base, n};
  rec.material = def.material;
  rec.collideGroups = def.collideWithGroups;
  rec.collideColliders = def.collideWithColliders;
  rec.quarantined = false;

  for (const ParticleDef& p : def.particles) {
    x.push_back(p.position);
    xPrev.push_back(p.position);
    corr.push_back(Vec3::Zero());
    xHome.push_back(p.position);
    v.push_back(p.pinned ? Vec3::Zero() : p.velocity);
    vSub.push_back(Vec3::Zero());
    contactCorr.push_back(Vec3::Zero());
    xStart.push_back(p.position);
    vStart.push_back(Vec3::Zero());
    mass.push_back(p.mass);
    invMass.push_back(p.pinned ? 0.0f : 1.0f / p.mass);
    w.push_back(invMass.back());
    hotDirty = true;
    radius.push_back(p.radius);
    owner.push_back(dense);
    rigidOf.push_back(kNone);
    hashActive.push_back(def.collideWithGroups ? 1 : 0);
  }

  rec.distances = {static_cast<std::uint32_t>(distances.size()),
                   static_cast<std::uint32_t>(def.distances.size())};
  std::vector<std::uint8_t> colours;
  const std::vector<std::uint32_t> order = colourOrder(def.distances, n, colours);
  distanceSlot.resize(distances.size() + def.distances.size());
  for (std::uint32_t k : order) {
    const DistanceDef& d = def.distances[k];
    const float rest = d.restLength >= 0.0f
                           ? d.restLength
                           : (def.particles[d.a].position - def.particles[d.b].position).norm();
    const bool simple =
        d.kind == DistanceKind::Equal && std::isinf(d.breakForce) && std::isinf(d.breakStrain);
    distanceSlot[rec.distances.first + k] = static_cast<std::uint32_t>(distances.size());
    distances.push_back({base + d.a, base + d.b, rest, d.compliance, 0.0f, d.breakForce,
                         d.breakStrain, k, d.kind, false, simple, colours[k]});
  }

  rec.volumes = {static_cast<std::uint32_t>(volumes.size()),
                 static_cast<std::uint32_t>(def.volumes.size())};
  for (const VolumeDef& vd : def.volumes) {
    const float rest =
        std::isnan(vd.restVolume)
            ? tetraVolume(def.particles[vd.p[0]].position, def.particles[vd.p[1]].position,
                          def.particles[vd.p[2]].position, def.particles[vd.p[3]].position)
            : vd.restVolume;
    volumes.push_back({{base + vd.p[0], base + vd.p[1], base + vd.p[2], base + vd.p[3]},
                       rest,
                       vd.compliance,
                       0.0f});
  }

  rec.attachments = {static_cast<std::uint32_t>(attachments.size()),
                     static_cast<std::uint32_t>(def.attachments.size())};
  for (const AttachmentDef& a : def.attachments)
    attachments.push_back({base + a.particle, a.target, a.compliance, 0.0f});

  rec.shapes = {static_cast<std::uint32_t>(shapes.size()),
                static_cast<std::uint32_t>(def.shapeMatches.size())};
  for (const ShapeMatchDef& s : def.shapeMatches) {
    ShapeC sc;
    sc.members = {static_cast<std::uint32_t>(shapeIdx.size()), 0};
    sc.stiffness = s.stiffness;
    sc.q = Quat::Identity();
    sc.mass = 0.0f;
    Vec3 c = Vec3::Zero();
    auto each = [&](auto&& f) {
      if (s.particles.empty())
        for (std::uint32_t i = 0; i < n; ++i) f(i);
      else
        for (std::uint32_t i : s.particles) f(i);
    };
    bool anyPinned = false;
    each([&](std::uint32_t i) {
      sc.mass += def.particles[i].mass;
      c += def.particles[i].mass * def.particles[i].position;
      anyPinned = anyPinned || def.particles[i].pinned;
    });
    c /= sc.mass;
    each([&](std::uint32_t i) {
      shapeIdx.push_back(base + i);
      shapeRest.push_back(def.particles[i].position - c);
      ++sc.members.count;
    });
    sc.rigid = s.stiffness >= 1.0f && !anyPinned;
    const std::uint32_t sIndex = static_cast<std::uint32_t>(shapes.size());
    if (sc.rigid)
      each([&](std::uint32_t i) {
        if (rigidOf[base + i] == kNone) rigidOf[base + i] = sIndex;
      });
    shapes.push_back(sc);
    RigidBodyState body;
    if (sc.rigid)
      each([&](std::uint32_t i) {
        if (rigidOf[base + i] == sIndex) body.mass += def.particles[i].mass;
      });
    body.invMass = body.mass > 0.0f ? 1.0f / body.mass : 0.0f;
    bodies.push_back(body);
  }

  rec.generals = {static_cast<std::uint32_t>(generals.size()),
                  static_cast<std::uint32_t>(def.generals.size())};
  for (const GeneralDef& gd : def.generals) {
    GeneralC gc{{static_cast<std::uint32_t>(generalIdx.size()),
                 static_cast<std::uint32_t>(gd.particles.size())},
                gd.evaluate,
                gd.inequality,
                gd.compliance,
                0.0f};
    for (std::uint32_t i : gd.particles) generalIdx.push_back(base + i);
    generals.push_back(std::move(gc));
    if (genX.size() < gd.particles.size()) {
      genX.resize(gd.particles.size());
      genGrad.resize(gd.particles.size());
      genW.resize(gd.particles.size());
    }
  }
  broken.reserve(distances.size());

  std::uint32_t slot;
  if (!freeSlots.empty()) {
    slot = freeSlots.back();
    freeSlots.pop_back();
  } else {
    slot = static_cast<std::uint32_t>(slots.size());
    slots.push_back({});
  }
  slots[slot].dense = dense;
  rec.slot = slot;
  groups.push_back(rec);
  return {slot, slots[slot].generation};
}

void ParticleWorld::Impl::remove(GroupHandle g) {
  const std::uint32_t dense = denseOf(g);
  active.clear();  // the last sub-step's contacts refer to the old layout
  const GroupRec rec = groups[dense];
  const std::uint32_t pShift = rec.particles.count;

  for (auto* arr : {&x, &xPrev, &xHome, &corr, &v, &vSub, &contactCorr, &xStart, &vStart})
    eraseRange(*arr, rec.particles);
  for (auto* arr : {&mass, &invMass, &w, &radius}) eraseRange(*arr, rec.particles);
  eraseRange(owner, rec.particles);
  eraseRange(rigidOf, rec.particles);
  eraseRange(hashActive, rec.particles);

  // Member ranges of shape and general constraints, removed with their owners.
  Range shapeMembers{0, 0}, generalMembers{0, 0};
  if (rec.shapes.count) {
    shapeMembers.first = shapes[rec.shapes.first].members.first;
    const ShapeC& last = shapes[rec.shapes.end() - 1];
    shapeMembers.count = last.members.end() - shapeMembers.first;
  }
  if (rec.generals.count) {
    generalMembers.first = generals[rec.generals.first].members.first;
    const GeneralC& last = generals[rec.generals.end() - 1];
    generalMembers.count = last.members.end() - generalMembers.first;
  }
  eraseRange(distances, rec.distances);
  hotDirty = true;
  eraseRange(distanceSlot, rec.distances);
  for (std::uint32_t k = rec.distances.first; k < distanceSlot.size(); ++k)
    distanceSlot[k] -= rec.distances.count;
  eraseRange(volumes, rec.volumes);
  eraseRange(attachments, rec.attachments);
  eraseRange(shapes, rec.shapes);
  eraseRange(bodies, rec.shapes);
  eraseRange(generals, rec.generals);
  eraseRange(shapeIdx, shapeMembers);
  eraseRange(shapeRest, shapeMembers);
  eraseRange(generalIdx, generalMembers);

  // Everything after the removed group moves down.
  const std::uint32_t pFirst = rec.particles.first;
  auto shiftP = [&](std::uint32_t& i) {
    if (i >= pFirst) i -= pShift;
  };
  for (std::uint32_t k = rec.distances.first; k < distances.size(); ++k) {
    shiftP(distances[k].a);
    shiftP(distances[k].b);
  }
  for (std::uint32_t k = rec.volumes.first; k < volumes.size(); ++k)
    for (auto& p : volumes[k].p) shiftP(p);
  for (std::uint32_t k = rec.attachments.first; k < attachments.size(); ++k)
    shiftP(attachments[k].particle);
  for (std::uint32_t k = shapeMembers.first; k < shapeIdx.size(); ++k) shiftP(shapeIdx[k]);
  for (std::uint32_t k = generalMembers.first; k < generalIdx.size(); ++k) shiftP(generalIdx[k]);
  for (std::uint32_t k = rec.shapes.first; k < shapes.size(); ++k)
    shapes[k].members.first -= shapeMembers.count;
  for (std::uint32_t k = rec.generals.first; k < generals.size(); ++k)
    generals[k].members.first -= generalMembers.count;
  for (std::uint32_t i = pFirst; i < owner.size(); ++i) {
    --owner[i];
    if (rigidOf[i] != kNone) rigidOf[i] -= rec.shapes.count;
  }

  std::erase_if(proxyAttachments, [dense](const ProxyAttachC& a) { return a.owner == dense; });
  for (ProxyAttachC& a : proxyAttachments) {
    if (a.owner > dense) --a.owner;
    shiftP(a.particle);
  }

  groups.erase(groups.begin() + dense);
  for (std::uint32_t k = dense; k < groups.size(); ++k) {
    GroupRec& r = groups[k];
    r.particles.first -= pShift;
    r.distances.first -= rec.distances.count;
    r.volumes.first -= rec.volumes.count;
    r.attachments.first -= rec.attachments.count;
    r.shapes.first -= rec.shapes.count;
    r.generals.first -= rec.generals.count;
    slots[r.slot].dense = k;
  }
  slots[rec.slot].dense = kNone;
  ++slots[rec.slot].generation;
  freeSlots.push_back(rec.slot);
}

// ---------------------------------------------------------------------------------------------
// The step

void ParticleWorld::Impl::findCandidates(float dt) {
  const std::size_t n = x.size();
  float vmax = 0.0f, rmax = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    if (w[i] > 0.0f) vmax = std::max(vmax, v[i].norm());
    rmax = std::max(rmax, radius[i]);
  }
  // Anything a particle can travel within the step, both partners moving.
  const float travel = (vmax + settings.gravity.norm() * dt) * dt;
  const float margin = settings.contactMargin + 2.0f * travel;

  pairs.clear();
  // Pairs need two groups that collide with groups.
  std::uint32_t colliding = 0;
  for (const GroupRec& g : groups) colliding += g.collideGroups ? 1u : 0u;
  if (colliding > 1) {
    hash.build(x, hashActive, 2.0f * rmax + margin);
    hash.findPairs(
        x, radius, margin,
        [this](std::uint32_t a, std::uint32_t b) {
          return owner[a] != owner[b] && (w[a] > 0.0f || w[b] > 0.0f);
        },
        pairs);
  }

  // A bounding sphere per group: a shape whose distance from its centre exceeds its radius
  // plus the reach cannot touch any of its particles (distances are 1-Lipschitz), so far
  // shapes cost one distance per group instead of one per particle.
  groupCentre.resize(groups.size());
  groupRadius.resize(groups.size());
  for (std::size_t k = 0; k < groups.size(); ++k) {
    Aabb box;
    float rg = 0.0f;
    for (std::uint32_t i = groups[k].particles.first; i < groups[k].particles.end(); ++i) {
      box.min = box.min.cwiseMin(x[i]);
      box.max = box.max.cwiseMax(x[i]);
      rg = std::max(rg, radius[i]);
    }
    groupCentre[k] = 0.5f * (box.min + box.max);
    groupRadius[k] = 0.5f * (box.max - box.min).norm() + rg + settings.contactMargin + travel;
  }

  statics.clear();
  for (std::uint32_t c = 0; c < colliders.size(); ++c) {
    if (!colliders[c].alive) continue;
    const Collider& col = colliders[c].collider;
    for (std::size_t k = 0; k < groups.size(); ++k) {
      const GroupRec& g = groups[k];
      if (!g.collideColliders) continue;
      if (closestSurface(col, col.pose, groupCentre[k], groupRadius[k]).distance >= groupRadius[k])
        continue;
      for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
        if (w[i] <= 0.0f) continue;
        const float reach = radius[i] + settings.contactMargin + travel;
        if (closestSurface(col, col.pose, x[i], reach).distance < reach) statics.push_back({i, c});
      }
    }
  }
  proxyCands.clear();
  for (std::uint32_t k = 0; k < proxies.size(); ++k) {
    const ProxyRec& pr = proxies[k];
    if (!pr.alive) continue;
    const float spin = pr.omega.norm();
    for (std::uint32_t sh = 0; sh < pr.shapes.size(); ++sh) {
      const Pose world = worldPose(pr.pose, pr.shapes[sh].pose);
      for (std::size_t gk = 0; gk < groups.size(); ++gk) {
        const GroupRec& g = groups[gk];
        if (!g.collideColliders) continue;
        // Both move: the particle up to `travel`, the body's point there up to
        // (|v| + |omega| |x - c|) dt.
        const float groupReach =
            groupRadius[gk] +
            (pr.v.norm() + spin * ((groupCentre[gk] - pr.pose.position).norm() + groupRadius[gk])) *
                dt;
        if (closestSurface(pr.shapes[sh], world, groupCentre[gk], groupReach).distance >=
            groupReach)
          continue;
        for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
          if (w[i] <= 0.0f) continue;
          const float bodyTravel = (pr.v.norm() + spin * (x[i] - pr.pose.position).norm()) * dt;
          const float reach = radius[i] + settings.contactMargin + travel + bodyTravel;
          if (closestSurface(pr.shapes[sh], world, x[i]).distance < reach)
            proxyCands.push_back({i, k, sh});
        }
      }
    }
  }
  // Candidates are new each step: no warm start carries over from the last one.
  const std::size_t candidates = pairs.size() + statics.size() + proxyCands.size();
  warmNormal.resize(candidates);
  warmFriction.resize(candidates);
  warmStamp.assign(candidates, 0u);
  ++substepCount;  // makes every stamp stale
}

// Moves positions only: velocities come from the sub-steps' corrections, so nothing done
// here can add energy. Shape matching between the sweeps lets a rigid cluster leave an overlap
// as a whole instead of being squashed against it.
void ParticleWorld::Impl::preStabilize() {
  for (int it = 0; it < settings.preStabilizationIterations; ++it) {
    if (it > 0) solveShapes();
    float deepest = 0.0f;
    for (const detail::CandidatePair& p : pairs) {
      const float ws = w[p.a] + w[p.b];
      const Vec3 d = x[p.a] - x[p.b];
      const float len = d.norm();
      const float pen = radius[p.a] + radius[p.b] - len;
      if (pen <= 0.0f || ws <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
      x[p.a] += (pen * w[p.a] / ws) * n;
      x[p.b] -= (pen * w[p.b] / ws) * n;
    }
    for (const StaticCandidate& s : statics) {
      const Collider& col = colliders[s.collider].collider;
      const SurfacePoint sp = closestSurface(col, col.pose, x[s.particle], radius[s.particle]);
      const float pen = radius[s.particle] - sp.distance;
      if (pen <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      x[s.particle] += pen * sp.normal;
    }
    // Bodies simulated elsewhere are not moved here: the particles leave them.
    for (const ProxyCandidate& c : proxyCands) {
      const ProxyRec& pr = proxies[c.proxy];
      const SurfacePoint sp = closestSurface(
          pr.shapes[c.shape], worldPose(pr.pose, pr.shapes[c.shape].pose), x[c.particle]);
      const float pen = radius[c.particle] - sp.distance;
      if (pen <= 0.0f) continue;
      deepest = std::max(deepest, pen);
      x[c.particle] += pen * sp.normal;
    }
    if (deepest <= settings.preStabilizationTolerance) break;
  }
}

void ParticleWorld::Impl::measureBody(std::uint32_t k) {
  const ShapeC& s = shapes[k];
  RigidBodyState& b = bodies[k];
  const Vec3 origin = x[shapeIdx[s.members.first]];  // small offsets: less rounding
  Vec3 c = Vec3::Zero();
  for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
    const std::uint32_t i = shapeIdx[j];
    if (rigidOf[i] == k) c += mass[i] * (x[i] - origin);
  }
  b.c = origin + c / b.mass;
  b.inertia = Mat3::Zero();
  for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
    const std::uint32_t i = shapeIdx[j];
    if (rigidOf[i] != k) continue;
    const Vec3 r = x[i] - b.c;
    b.inertia += mass[i] * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
  }
  b.invInertia = safeInverseInertia(b.inertia, &b.axes, &b.principal);
  if (!b.tracked) {
    b.momentum = Vec3::Zero();
    b.angularMomentum = Vec3::Zero();
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      b.momentum += mass[i] * v[i];
      b.angularMomentum += mass[i] * (x[i] - b.c).cross(v[i]);
    }
    b.tracked = true;
  }
}

bool ParticleWorld::Impl::isLiveBody(std::uint32_t k) const {
  return shapes[k].rigid && !groups[owner[shapeIdx[shapes[k].members.first]]].quarantined;
}

// Free particles: x += h v + h^2 g / 2. Particles of rigid clusters move as their body would:
// c += h V + h^2 g / 2 and a rotation by omega h about c, so free flight needs no correction.
// Proxies move with their velocities (the real body had gravity applied by its own world).
void ParticleWorld::Impl::advanceProxies(float h) {
  for (ProxyRec& pr : proxies) {
    if (!pr.alive) continue;
    pr.posePrev = pr.pose;
    pr.vStart = pr.v;
    pr.omegaStart = pr.omega;
    pr.pose.position += h * pr.v;
    if (pr.invInertiaLocal.isZero()) {
      // Kinematic: it turns at the angular velocity it was given.
      const float angle = pr.omega.norm() * h;
      if (angle > 0.0f)
        pr.pose.orientation =
            (Quat(Eigen::AngleAxisf(angle, pr.omega.normalized())) * pr.pose.orientation)
                .normalized();
      updateProxyInertia(pr);
      continue;
    }
    // A free body turns torque-free: its angular momentum is kept and its energy too (see
    // freeRotation), so particle + proxy momenta add up however long the contact lasts.
    const Mat3 axes = pr.pose.orientation.toRotationMatrix();
    Vec3 principal = Vec3::Zero();
    for (int k = 0; k < 3; ++k)
      if (pr.invInertiaLocal[k] > 0.0f) principal[k] = 1.0f / pr.invInertiaLocal[k];
    const Vec3 angularMomentum = axes * principal.asDiagonal() * axes.transpose() * pr.omega;
    pr.pose.orientation =
        (Quat(freeRotation(axes, principal, angularMomentum, h)) * pr.pose.orientation)
            .normalized();
    updateProxyInertia(pr);
    pr.omega = pr.invInertiaWorld * angularMomentum;
  }
}

void ParticleWorld::Impl::predict(float h) {
  advanceProxies(h);
  const Vec3 dg = (0.5f * h * h) * settings.gravity;
  for (std::uint32_t k = 0; k < shapes.size(); ++k)
    if (isLiveBody(k)) measureBody(k);  // at the positions before the move
  // vSub and xHome serve contacts only: a step without contact candidates skips them.
  const bool contacts = !pairs.empty() || !statics.empty() || !proxyCands.empty();
  const std::size_t n = x.size();
  if (contacts) {
    std::copy(v.begin(), v.end(), vSub.begin());
    std::copy(x.begin(), x.end(), xHome.begin());
    std::fill(contactCorr.begin(), contactCorr.end(), Vec3::Zero());
  }
  std::copy(x.begin(), x.end(), xPrev.begin());
  Vec3* __restrict px = x.data();
  const Vec3* __restrict pv = v.data();
  const float* __restrict pw = w.data();
  for (std::size_t i = 0; i < n; ++i)
    if (pw[i] > 0.0f) px[i] += h * pv[i] + dg;
  std::fill(corr.begin(), corr.end(), Vec3::Zero());
  for (std::uint32_t k = 0; k < shapes.size(); ++k) {
    if (!isLiveBody(k)) continue;
    RigidBodyState& b = bodies[k];
    b.v = b.momentum * b.invMass;
    b.omega = b.invInertia * b.angularMomentum;
    b.vStart = b.v;
    b.omegaStart = b.omega;
    const Mat3 rot = freeRotation(b.axes, b.principal, b.angularMomentum, h);
    const Vec3 move = h * b.v + dg;
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      x[i] = b.c + move + rot * (xPrev[i] - b.c);
    }
  }
}

#if defined(__SSE2__)
inline void ParticleWorld::Impl::projectFour(SweepParticle* ps, DistanceHot* hk) {
  __m128 d[4];
  for (int j = 0; j < 4; ++j)
    d[j] = _mm_sub_ps(_mm_load_ps(ps[hk[j].a].x.data()), _mm_load_ps(ps[hk[j].b].x.data()));
  __m128 dx = d[0], dy = d[1], dz = d[2], dw = d[3];
  _MM_TRANSPOSE4_PS(dx, dy, dz, dw);  // now lanes are constraints
  const __m128 len2 =
      _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
  const __m128 len = _mm_sqrt_ps(len2);
  const __m128 ok = _mm_cmpgt_ps(len, _mm_set1_ps(1e-12f));
  const __m128 rest = _mm_setr_ps(hk[0].rest, hk[1].rest, hk[2].rest, hk[3].rest);
  const __m128 c = _mm_sub_ps(len, rest);
  const __m128 invDenom =
      _mm_setr_ps(hk[0].invDenom, hk[1].invDenom, hk[2].invDenom, hk[3].invDenom);
  // Lanes with coincident particles get no correction (and divide by 1, not by 0).
  const __m128 safeLen = _mm_or_ps(_mm_and_ps(ok, len), _mm_andnot_ps(ok, _mm_set1_ps(1.0f)));
  const __m128 s = _mm_and_ps(ok, _mm_div_ps(_mm_sub_ps(_mm_setzero_ps(), c), safeLen));
  const __m128 lambda = _mm_and_ps(ok, _mm_mul_ps(_mm_sub_ps(_mm_setzero_ps(), c), invDenom));
  alignas(16) float lv[4];
  _mm_store_ps(lv, lambda);
  // Corrections in constraint-per-lane form, transposed back to one vector per constraint.
  const __m128 sa = _mm_mul_ps(s, _mm_setr_ps(hk[0].ka, hk[1].ka, hk[2].ka, hk[3].ka));
  const __m128 sb = _mm_mul_ps(s, _mm_setr_ps(hk[0].kb, hk[1].kb, hk[2].kb, hk[3].kb));
  __m128 ax = _mm_mul_ps(sa, dx), ay = _mm_mul_ps(sa, dy), az = _mm_mul_ps(sa, dz),
         aw = _mm_setzero_ps();
  __m128 bx = _mm_mul_ps(sb, dx), by = _mm_mul_ps(sb, dy), bz = _mm_mul_ps(sb, dz),
         bw = _mm_setzero_ps();
  _MM_TRANSPOSE4_PS(ax, ay, az, aw);
  _MM_TRANSPOSE4_PS(bx, by, bz, bw);
  const __m128 da[4] = {ax, ay, az, aw}, db[4] = {bx, by, bz, bw};
  for (int j = 0; j < 4; ++j) {
    hk[j].lambda = lv[j];
    float* xa = ps[hk[j].a].x.data();
    float* ca = ps[hk[j].a].corr.data();
    float* xb = ps[hk[j].b].x.data();
    float* cb = ps[hk[j].b].corr.data();
    _mm_store_ps(xa, _mm_add_ps(_mm_load_ps(xa), da[j]));
    _mm_store_ps(ca, _mm_add_ps(_mm_load_ps(ca), da[j]));
    _mm_store_ps(xb, _mm_sub_ps(_mm_load_ps(xb), db[j]));
    _mm_store_ps(cb, _mm_sub_ps(_mm_load_ps(cb), db[j]));
  }
}
#endif

void ParticleWorld::Impl::rebuildDistanceHot(float h) {
  const float invH2 = 1.0f / (h * h);
  distanceHot.resize(distances.size());
  for (std::size_t k = 0; k < distances.size(); ++k) {
    const DistanceC& d = distances[k];
    const float denom = w[d.a] + w[d.b] + d.compliance * invH2;
    const float inv = denom > 0.0f ? 1.0f / denom : 0.0f;
    const bool starts =
        k == 0 || d.colour != distances[k - 1].colour || owner[d.a] != owner[distances[k - 1].a];
    distanceHot[k] = {
        d.a,          d.b, d.rest,   w[d.a] * inv,
        w[d.b] * inv, inv, d.lambda, (d.simple && !d.broken ? 1u : 0u) | (starts ? 2u : 0u)};
  }
  hotH = h;
  hotDirty = false;
}

void ParticleWorld::Impl::solveDistances(float h) {
  if (hotDirty || h != hotH) rebuildDistanceHot(h);
  const float invH2 = 1.0f / (h * h);
  // The sweep works on a padded copy holding each particle's position and correction in one
  // 32-byte record: one cache line per particle touched instead of two, and aligned 4-wide
  // arithmetic. The copies in and out are two linear passes; the sweep itself visits each
  // particle about 2 * links / particles times in scattered order, which is what costs.
  const std::size_t n = x.size();
  sweep.resize(n);
  // Distances are the first corrections of a sub-step: corr is still zero here.
  {
    const float* __restrict src = x.data()->data();
    SweepParticle* __restrict dst = sweep.data();
    for (std::size_t i = 0; i < n; ++i) {
      dst[i].x = Eigen::Vector4f(src[3 * i], src[3 * i + 1], src[3 * i + 2], 0.0f);
      dst[i].corr.setZero();
    }
  }
  SweepParticle* __restrict ps = sweep.data();
  DistanceHot* __restrict hot = distanceHot.data();
  const std::size_t count = distanceHot.size();
  bool general = false;
  for (std::size_t k = 0; k < count; ++k) {
    DistanceHot& hk = hot[k];
    if (!(hk.fast & 1u)) {
      general = true;
      continue;
    }
#if defined(__SSE2__)
    // Four constraints of one colour run share no particle: project them together, with one
    // square root and one division for all four (those bound the scalar loop's speed). Each
    // lane computes exactly what the scalar code below would.
    if (k + 3 < count && (hot[k + 1].fast & hot[k + 2].fast & hot[k + 3].fast & 1u) &&
        !((hot[k + 1].fast | hot[k + 2].fast | hot[k + 3].fast) & 2u)) {
      projectFour(ps, hot + k);
      k += 3;
      continue;
    }
#endif
    // The common case inline: with one iteration per sub-step lambda starts at 0, so
    // dlambda = -C / (w_a + w_b + alpha~); the corrections are w dlambda n.
    SweepParticle& pa = ps[hk.a];
    SweepParticle& pb = ps[hk.b];
    const Eigen::Vector4f d = pa.x - pb.x;
    const float len = std::sqrt(d.dot(d));
    if (!(len > 1e-12f)) {
      hk.lambda = 0.0f;
      continue;
    }
    const float c = len - hk.rest;
    hk.lambda = -c * hk.invDenom;
    const float s = -c / len;
    const Eigen::Vector4f da = (hk.ka * s) * d, db = (hk.kb * s) * d;
    pa.x += da;
    pa.corr += da;
    pb.x -= db;
    pb.corr -= db;
  }
  {
    float* __restrict xo = x.data()->data();
    float* __restrict co = corr.data()->data();
    const SweepParticle* __restrict src = sweep.data();
    for (std::size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        xo[3 * i + c] = src[i].x[c];
        co[3 * i + c] = src[i].corr[c];
      }
    }
  }
  if (!general) return;
  // The rest (inequalities, breakable links) by the general kernel, after the fast sweep.
  for (std::size_t k = 0; k < count; ++k) {
    DistanceC& d = distances[k];
    if ((hot[k].fast & 1u) || d.broken) continue;
    const std::uint32_t a = d.a, b = d.b;
    d.lambda = 0.0f;
    Vec3 da, db;
    const float c = solveDistance(x[a], w[a], x[b], w[b], d.rest, d.kind, d.compliance * invH2,
                                  d.lambda, da, db);
    hot[k].lambda = d.lambda;
    move(a, da);
    move(b, db);
    const float force = std::fabs(d.lambda) * invH2;
    const float strain = d.rest > 0.0f ? std::fabs(c) / d.rest : 0.0f;
    if (force > d.breakForce || strain > d.breakStrain) {
      d.broken = true;
      hot[k].fast &= ~1u;
      const std::uint32_t dense = owner[a];
      const GroupRec& g = groups[dense];
      broken.push_back({handleOf(dense), d.defIndex, a - g.particles.first, b - g.particles.first,
                        force, strain});
    }
  }
}

void ParticleWorld::Impl::solveVolumes(float h) {
  const float invH2 = 1.0f / (h * h);
  for (VolumeC& vc : volumes) {
    vc.lambda = 0.0f;
    const Vec3 px[4] = {x[vc.p[0]], x[vc.p[1]], x[vc.p[2]], x[vc.p[3]]};
    const float pw[4] = {w[vc.p[0]], w[vc.p[1]], w[vc.p[2]], w[vc.p[3]]};
    Vec3 dx[4];
    solveVolume(px, pw, vc.rest, vc.compliance * invH2, vc.lambda, dx);
    for (int j = 0; j < 4; ++j) move(vc.p[j], dx[j]);
  }
}

// C = |x - target| (a distance constraint of rest length 0 to a kinematic point).
void ParticleWorld::Impl::solveAttachments(float h) {
  const float invH2 = 1.0f / (h * h);
  for (AttachC& a : attachments) {
    a.lambda = 0.0f;
    Vec3 dx, unused;
    solveDistance(x[a.particle], w[a.particle], a.target, 0.0f, 0.0f, DistanceKind::Equal,
                  a.compliance * invH2, a.lambda, dx, unused);
    move(a.particle, dx);
  }
}

// C = |x - (c + R l)|, two-way: the particle moves by its share, the body takes the rest as an
// impulse at the attachment point.
void ParticleWorld::Impl::solveProxyAttachments(float h) {
  const float invH2 = 1.0f / (h * h);
  for (ProxyAttachC& a : proxyAttachments) {
    a.lambda = 0.0f;
    ProxyRec& pr = proxies[a.proxy];
    const Vec3 target = pr.pose.position + pr.pose.orientation * a.local;
    const Vec3 d = x[a.particle] - target;
    const float len = d.norm();
    if (!(len > 1e-12f)) continue;
    const Vec3 n = d / len;
    const float wp = w[a.particle], wb = proxyInverseMass(pr, target, n);
    const float alphaTilde = a.compliance * invH2;
    const float denom = wp + wb + alphaTilde;
    if (denom <= 0.0f) continue;
    const float dlambda = (-len - alphaTilde * a.lambda) / denom;
    a.lambda += dlambda;
    move(a.particle, (wp * dlambda) * n);
    proxyCorrection(pr, target, -dlambda * n, h);
  }
}

void ParticleWorld::Impl::solveGenerals(float h) {
  const float invH2 = 1.0f / (h * h);
  for (GeneralC& gc : generals) {
    gc.lambda = 0.0f;
    const std::uint32_t m = gc.members.count;
    for (std::uint32_t j = 0; j < m; ++j) {
      const std::uint32_t i = generalIdx[gc.members.first + j];
      genX[j] = x[i];
      genGrad[j] = Vec3::Zero();
      genW[j] = w[i];
    }
    const float c =
        gc.evaluate(std::span<const Vec3>(genX.data(), m), std::span<Vec3>(genGrad.data(), m));
    const float dlambda = solveGeneral(std::span<const float>(genW.data(), m), c,
                                       std::span<const Vec3>(genGrad.data(), m), gc.inequality,
                                       gc.compliance * invH2, gc.lambda);
    for (std::uint32_t j = 0; j < m; ++j)
      move(generalIdx[gc.members.first + j], (genW[j] * dlambda) * genGrad[j]);
  }
}

// Shape matching (Mueller et al. 2005): goal g_i = c + R q_i, R the rotation part of
// A = sum m_i p_i q_i^T by warm-started robust extraction. In exact arithmetic the move
// d_i = k (g_i - x_i) changes neither the centroid nor the angular momentum. In single
// precision the centroid's rounding would shift every particle alike, a systematic drift of
// momentum (about 1e-4 relative per step), so the residual net translation and rotation of the
// d_i are removed explicitly: both are then conserved to rounding of the small d_i themselves.
void ParticleWorld::Impl::solveShapes() {
  for (ShapeC& s : shapes) {
    const std::uint32_t b = s.members.first, e = s.members.end();
    const Vec3 origin = x[shapeIdx[b]];  // offsets from a member keep the sums small
    Vec3 c = Vec3::Zero();
    for (std::uint32_t k = b; k < e; ++k) c += mass[shapeIdx[k]] * (x[shapeIdx[k]] - origin);
    c /= s.mass;
    Mat3 a = Mat3::Zero();
    for (std::uint32_t k = b; k < e; ++k)
      a += (mass[shapeIdx[k]] * (x[shapeIdx[k]] - origin - c)) * shapeRest[k].transpose();
    extractRotation(a, s.q, 20);
    const Mat3 r = s.q.toRotationMatrix();
    Vec3 meanMove = Vec3::Zero(), torque = Vec3::Zero();
    Mat3 inertia = Mat3::Zero();
    for (std::uint32_t k = b; k < e; ++k) {
      const std::uint32_t i = shapeIdx[k];
      const Vec3 p = x[i] - origin - c;
      const Vec3 d = s.stiffness * (r * shapeRest[k] - p);
      meanMove += mass[i] * d;
      torque += mass[i] * p.cross(d);
      inertia += mass[i] * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
    }
    meanMove /= s.mass;
    const Vec3 spin = safeInverseInertia(inertia) * torque;
    const std::uint32_t self = static_cast<std::uint32_t>(&s - shapes.data());
    for (std::uint32_t k = b; k < e; ++k) {
      const std::uint32_t i = shapeIdx[k];
      if (w[i] <= 0.0f) continue;
      const Vec3 p = x[i] - origin - c;
      const Vec3 d = s.stiffness * (r * shapeRest[k] - p);
      // A rigid body's own shape matching exerts no net impulse on it: its (rounding-level)
      // displacement stays out of the corrections the velocity pass turns into impulses.
      if (rigidOf[i] == self)
        x[i] += d - meanMove - spin.cross(p);
      else
        move(i, d - meanMove - spin.cross(p));
    }
  }
}

// Contacts: C = |xa - xb| - (ra + rb) >= 0 between particles of different groups, and
// C = distance(x) - r >= 0 against colliders. Overlap present at the start of the sub-step is
// resolved without velocity (see separate()). Static friction acts at position level
// (Macklin et al. 2014, section 6.1: a contact whose tangential displacement is below
// mu_s * depth sticks); kinetic friction acts in the velocity pass, bounded by mu_k times the
// contact's whole normal impulse (position correction plus velocity pass), as in Mueller et
// al. 2020. Doing the kinetic part at position level alone would see only the positional share
// of the normal impulse and brake too little.
void ParticleWorld::Impl::solveContacts(float h) {
  active.clear();
  // Static friction acts at position level on resting contacts only. In an impact the
  // position correction of a tangential displacement would change angular momentum by
  // dx x (v_a - v_b) (first order in h); the velocity pass's friction handles impacts.
  const float resting = restingSpeed(h);
  for (std::uint32_t slot = 0; slot < pairs.size(); ++slot) {
    const std::uint32_t a = pairs[slot].a, b = pairs[slot].b;
    const float ws = w[a] + w[b];
    if (ws <= 0.0f) continue;
    const Vec3 d = x[a] - x[b];
    const float len = d.norm();
    const float pen = radius[a] + radius[b] - len;
    if (pen <= 0.0f) continue;
    // Coincident particles of two groups: separate them along +Y, deterministically.
    const Vec3 n = len > 1e-12f ? Vec3(d / len) : Vec3::UnitY();
    const float sa = w[a] / ws, sb = w[b] / ws;
    const float old = std::clamp(radius[a] + radius[b] - (xHome[a] - xHome[b]).norm(), 0.0f, pen);
    separate(a, (pen * sa) * n, (old * sa) * n);
    separate(b, (-pen * sb) * n, (-old * sb) * n);
    const Material& ma = groups[owner[a]].material;
    const Material& mb = groups[owner[b]].material;
    const Vec3 rel = (x[a] - xPrev[a]) - (x[b] - xPrev[b]);
    const Vec3 tangential = rel - n.dot(rel) * n;
    const float vnBefore = n.dot(vSub[a] - vSub[b]);
    if (std::fabs(vnBefore) <= resting &&
        tangential.norm() < combineFriction(ma.staticFriction, mb.staticFriction) * pen) {
      contactMove(a, -sa * tangential);
      contactMove(b, sb * tangential);
    }
    active.push_back({a, b, n, n.dot(vSub[a] - vSub[b]),
                      combineRestitution(ma.restitution, mb.restitution),
                      combineFriction(ma.kineticFriction, mb.kineticFriction),
                      (pen - old) / (h * ws), 0.0f, Vec3::Zero(), slot, kNone});
  }
  for (std::uint32_t k = 0; k < statics.size(); ++k) {
    const StaticCandidate& s = statics[k];
    const std::uint32_t i = s.particle;
    const Collider& col = colliders[s.collider].collider;
    const SurfacePoint sp = closestSurface(col, col.pose, x[i], radius[i]);
    const float pen = radius[i] - sp.distance;
    if (pen <= 0.0f) continue;
    const Vec3& n = sp.normal;
    const float old = std::clamp(
        radius[i] - closestSurface(col, col.pose, xHome[i], radius[i]).distance, 0.0f, pen);
    separate(i, pen * n, old * n);
    const Material& m = groups[owner[i]].material;
    const Vec3 rel = x[i] - xPrev[i];
    const Vec3 tangential = rel - n.dot(rel) * n;
    if (std::fabs(n.dot(vSub[i])) <= resting &&
        tangential.norm() < combineFriction(m.staticFriction, col.material.staticFriction) * pen)
      contactMove(i, -tangential);
    active.push_back(
        {i, kNone, n, n.dot(vSub[i]), combineRestitution(m.restitution, col.material.restitution),
         combineFriction(m.kineticFriction, col.material.kineticFriction), (pen - old) / (h * w[i]),
         0.0f, Vec3::Zero(), static_cast<std::uint32_t>(pairs.size()) + k, kNone});
  }
  // Particles against rigid proxies: a two-body contact. The particle moves by its share
  // w_p / (w_p + w_body) of the depth; the body's share becomes an impulse on it, so it
  // answers in the following sub-steps and the owner gets it back (Mueller et al. 2020).
  const std::uint32_t proxyBase = static_cast<std::uint32_t>(pairs.size() + statics.size());
  for (std::uint32_t k = 0; k < proxyCands.size(); ++k) {
    const ProxyCandidate& c = proxyCands[k];
    const std::uint32_t i = c.particle;
    ProxyRec& pr = proxies[c.proxy];
    const Collider& shape = pr.shapes[c.shape];
    const SurfacePoint sp = closestSurface(shape, worldPose(pr.pose, shape.pose), x[i]);
    const float pen = radius[i] - sp.distance;
    if (pen <= 0.0f) continue;
    const Vec3& n = sp.normal;
    // Impulses act at the particle's centre on both sides, so that they exert no net torque
    // (a particle has no rotation of its own).
    const Vec3 point = x[i];
    const float wb = proxyInverseMass(pr, point, n);
    const float ws = w[i] + wb;
    const float sa = w[i] / ws;
    const float oldDepth =
        radius[i] - closestSurface(shape, worldPose(pr.posePrev, shape.pose), xHome[i]).distance;
    const float old = std::clamp(oldDepth, 0.0f, pen);
    separate(i, (pen * sa) * n, (old * sa) * n);
    // Both sides take the positional impulse at the particle's corrected position, where the
    // velocity pass will see it on a rigid cluster: angular momentum about any point is kept.
    proxyCorrection(pr, x[i], (-(pen - old) / ws) * n, h);
    const Material& m = groups[owner[i]].material;
    const Vec3 rel = (x[i] - xPrev[i]) - h * proxyVelocity(pr, point);
    const Vec3 tangential = rel - n.dot(rel) * n;
    const float vnBefore = n.dot(vSub[i] - proxyVelocity(pr, point));
    if (std::fabs(vnBefore) <= resting &&
        tangential.norm() < combineFriction(m.staticFriction, pr.material.staticFriction) * pen &&
        tangential.norm() > 0.0f) {
      const float wt = w[i] + proxyInverseMass(pr, point, tangential.normalized());
      contactMove(i, (-w[i] / wt) * tangential);
      proxyCorrection(pr, x[i], tangential / wt, h);
    }
    active.push_back({i, kNone, n, vnBefore,
                      combineRestitution(m.restitution, pr.material.restitution),
                      combineFriction(m.kineticFriction, pr.material.kineticFriction),
                      (pen - old) / (h * ws), 0.0f, Vec3::Zero(), proxyBase + k, c.proxy});
  }
}

void ParticleWorld::Impl::updateVelocities(float h) {
  // v = (x - x*) / h + h g / 2 with x - x* = h v + h^2 g / 2 + corrections, written so that
  // the rounding of x does not enter.
  const float invH = 1.0f / h;
  const Vec3 dv = h * settings.gravity;
  const float keep = std::max(0.0f, 1.0f - settings.linearDamping * h);
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (w[i] > 0.0f)
      v[i] = (v[i] + dv + corr[i] * invH) * keep;
    else
      v[i] = Vec3::Zero();
  }
}

// ---- the velocity pass's energy guard ----
// Contacts never add kinetic energy, whatever e <= 1, friction and the number of contacts.
// Newton's law v_n' = -e v_n applied contact by contact can raise the energy of a body with
// several coupled contacts (a known property of the Newton law; Stronge's energetic law does
// not do it). The guard makes it impossible: per contact island (free particles, rigid
// clusters and proxies linked by this sub-step's contacts), the kinetic energy after the pass
// may not exceed the energy the island would have with no contact this sub-step (its entry
// velocities less what its contact corrections gave it). An island that would is solved again
// fully inelastically (projected Gauss-Seidel with targets 0 only ever removes energy), and the
// two solutions are blended, v = v_0 + s (v_e - v_0), with the largest s in [0, 1] that keeps
// the bound. Blending two feasible impulse sets gives a feasible one (non-negative normal
// impulses, friction inside its cone), so the result is still a contact solution. Islands
// touched by a kinematic proxy are driven from outside and not guarded.
void ParticleWorld::Impl::islandsOfContacts() {
  const std::uint32_t nodes = nodeCount();
  islandParent.resize(nodes);
  std::iota(islandParent.begin(), islandParent.end(), 0u);
  islandFlag.assign(nodes, 0);
  contactIsland.resize(active.size());
  for (const ActiveContact& ct : active) {
    const std::uint32_t a = islandRoot(nodeOfParticle(ct.a));
    std::uint32_t b = kNone;
    if (ct.b != kNone && w[ct.b] > 0.0f) b = islandRoot(nodeOfParticle(ct.b));
    if (ct.proxy != kNone) b = islandRoot(nodeOfProxy(ct.proxy));
    if (b != kNone && a != b) islandParent[std::max(a, b)] = std::min(a, b);
  }
  islandNodes.clear();
  auto touch = [&](std::uint32_t node) {
    if (islandFlag[node] & 4) return;
    islandFlag[node] |= 4;  // listed
    islandNodes.push_back(node);
  };
  for (std::size_t q = 0; q < active.size(); ++q) {
    const ActiveContact& ct = active[q];
    contactIsland[q] = islandRoot(nodeOfParticle(ct.a));
    touch(nodeOfParticle(ct.a));
    if (ct.b != kNone && w[ct.b] > 0.0f) touch(nodeOfParticle(ct.b));
    if (ct.proxy != kNone) {
      touch(nodeOfProxy(ct.proxy));
      if (proxies[ct.proxy].invMass <= 0.0f) islandFlag[contactIsland[q]] |= 2;  // driven
    }
  }
}

double ParticleWorld::Impl::nodeEnergy(std::uint32_t node) const {
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  if (node < n) return w[node] > 0.0f ? 0.5 * double(mass[node]) * v[node].squaredNorm() : 0.0;
  if (node < nb) {
    const RigidBodyState& b = bodies[node - n];
    return 0.5 * double(b.mass) * b.v.squaredNorm() +
           0.5 * double(b.omega.dot(b.inertia * b.omega));
  }
  const ProxyRec& pr = proxies[node - nb];
  if (pr.invMass <= 0.0f) return 0.0;
  const Vec3 local = pr.pose.orientation.conjugate() * pr.omega;
  double e = 0.5 * double(pr.v.squaredNorm()) / pr.invMass;
  for (int k = 0; k < 3; ++k)
    if (pr.invInertiaLocal[k] > 0.0f)
      e += 0.5 * double(local[k] * local[k]) / pr.invInertiaLocal[k];
  return e;
}

void ParticleWorld::Impl::restoreNode(std::uint32_t node, const Vec3& lin, const Vec3& ang) {
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  if (node < n) {
    v[node] = lin;
  } else if (node < nb) {
    bodies[node - n].v = lin;
    bodies[node - n].omega = ang;
  } else {
    proxies[node - nb].v = lin;
    proxies[node - nb].omega = ang;
  }
}

// Entry state of every node in a contact island, and each island's reference energy: the
// kinetic energy with this sub-step's contact corrections taken out.
void ParticleWorld::Impl::snapshotIslands(float h) {
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  const std::uint32_t nodes = nodeCount();
  nodeV.resize(nodes);
  nodeW.resize(nodes);
  islandRef.assign(nodes, 0.0);
  proxyImpulseEntry.resize(proxies.size());
  const float invH = 1.0f / h;
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    double ref = 0.0;
    if (node < n) {
      nodeV[node] = v[node];
      ref = 0.5 * double(mass[node]) * (v[node] - invH * contactCorr[node]).squaredNorm();
    } else if (node < nb) {
      const std::uint32_t k = node - n;
      const RigidBodyState& b = bodies[k];
      nodeV[node] = b.v;
      nodeW[node] = b.omega;
      Vec3 p = b.momentum, l = b.angularMomentum;
      const ShapeC& sc = shapes[k];
      for (std::uint32_t j = sc.members.first; j < sc.members.end(); ++j) {
        const std::uint32_t i = shapeIdx[j];
        if (rigidOf[i] != k) continue;
        const Vec3 ji = (mass[i] * invH) * contactCorr[i];
        p -= ji;
        l -= (x[i] - b.c).cross(ji);
      }
      ref = 0.5 * double(p.squaredNorm()) * b.invMass + 0.5 * double(l.dot(b.invInertia * l));
    } else {
      const std::uint32_t q = node - nb;
      const ProxyRec& pr = proxies[q];
      nodeV[node] = pr.v;
      nodeW[node] = pr.omega;
      proxyImpulseEntry[q] = pr.impulse;
      if (pr.invMass > 0.0f) {
        const Vec3 local = pr.posePrev.orientation.conjugate() * pr.omegaStart;
        ref = 0.5 * double(pr.vStart.squaredNorm()) / pr.invMass;
        for (int k = 0; k < 3; ++k)
          if (pr.invInertiaLocal[k] > 0.0f)
            ref += 0.5 * double(local[k] * local[k]) / pr.invInertiaLocal[k];
      }
    }
    islandRef[root] += ref;
  }
}

template <class Solve>
void ParticleWorld::Impl::guardIslandEnergy(Solve& solve) {
  const std::uint32_t nodes = nodeCount();
  islandElastic.assign(nodes, 0.0);
  for (std::uint32_t node : islandNodes) islandElastic[islandRoot(node)] += nodeEnergy(node);
  bool any = false;
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    if (root != node || (islandFlag[root] & 2)) continue;
    // Tolerance: the rounding of float velocities in double sums, ~1e-6 relative.
    if (islandElastic[root] > islandRef[root] * (1.0 + 1e-6) + 1e-12) {
      islandFlag[root] |= 1;
      any = true;
    }
  }
  if (!any) return;
  // Keep the elastic solution, restore the entry state, solve inelastically.
  nodeVe.resize(nodes);
  nodeWe.resize(nodes);
  proxyImpulseElastic.resize(proxies.size());
  const std::uint32_t n = static_cast<std::uint32_t>(x.size());
  const std::uint32_t nb = n + static_cast<std::uint32_t>(shapes.size());
  std::vector<std::uint8_t>& redo = islandFlag;
  for (std::uint32_t node : islandNodes) {
    if (!(redo[islandRoot(node)] & 1)) continue;
    if (node < n) {
      nodeVe[node] = v[node];
    } else if (node < nb) {
      nodeVe[node] = bodies[node - n].v;
      nodeWe[node] = bodies[node - n].omega;
    } else {
      nodeVe[node] = proxies[node - nb].v;
      nodeWe[node] = proxies[node - nb].omega;
      proxyImpulseElastic[node - nb] = proxies[node - nb].impulse;
      proxies[node - nb].impulse = proxyImpulseEntry[node - nb];
    }
    restoreNode(node, nodeV[node], nodeW[node]);
  }
  contactNormalElastic.resize(active.size());
  contactFrictionElastic.resize(active.size());
  for (std::size_t q = 0; q < active.size(); ++q) {
    if (!(redo[contactIsland[q]] & 1)) continue;
    contactNormalElastic[q] = active[q].normalImpulse;
    contactFrictionElastic[q] = active[q].frictionImpulse;
    active[q].normalImpulse = 0.0f;
    active[q].frictionImpulse = Vec3::Zero();
  }
  // Only flagged islands (bit 0): the solve's filter reads the flag as a boolean, so clear the
  // other bits of islands that are not re-solved.
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    if (!(islandFlag[root] & 1)) islandFlag[root] = 0;
  }
  solve(&islandFlag, false);
  // E(s) = E0 + s B + s^2 A over the island, with dv = v_e - v_0 per node.
  islandA.assign(nodes, 0.0);
  islandB.assign(nodes, 0.0);
  islandRef.resize(nodes);
  std::vector<double>& e0 = islandElastic;  // reused: inelastic energies
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    if (islandFlag[root] & 1) e0[root] = 0.0;
  }
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    if (!(islandFlag[root] & 1)) continue;
    e0[root] += nodeEnergy(node);
    double a = 0.0, b = 0.0;
    if (node < n) {
      const Vec3 dv = nodeVe[node] - v[node];
      a = 0.5 * double(mass[node]) * dv.squaredNorm();
      b = double(mass[node]) * double(v[node].dot(dv));
    } else if (node < nb) {
      const RigidBodyState& body = bodies[node - n];
      const Vec3 dv = nodeVe[node] - body.v, dw = nodeWe[node] - body.omega;
      a = 0.5 * double(body.mass) * dv.squaredNorm() + 0.5 * double(dw.dot(body.inertia * dw));
      b = double(body.mass) * double(body.v.dot(dv)) + double(body.omega.dot(body.inertia * dw));
    } else {
      const ProxyRec& pr = proxies[node - nb];
      if (pr.invMass > 0.0f) {
        const Vec3 dv = nodeVe[node] - pr.v;
        const Vec3 lw = pr.pose.orientation.conjugate() * pr.omega;
        const Vec3 ldw = pr.pose.orientation.conjugate() * (nodeWe[node] - pr.omega);
        a = 0.5 * double(dv.squaredNorm()) / pr.invMass;
        b = double(pr.v.dot(dv)) / pr.invMass;
        for (int k = 0; k < 3; ++k) {
          if (pr.invInertiaLocal[k] <= 0.0f) continue;
          a += 0.5 * double(ldw[k] * ldw[k]) / pr.invInertiaLocal[k];
          b += double(lw[k] * ldw[k]) / pr.invInertiaLocal[k];
        }
      }
    }
    islandA[root] += a;
    islandB[root] += b;
  }
  // The blend factor per island, kept in islandA (no longer needed after this).
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    if (root != node || !(islandFlag[root] & 1)) continue;
    const double a = islandA[root], b = islandB[root], slack = islandRef[root] - e0[root];
    double sBlend = 0.0;
    if (slack > 0.0) {
      if (a <= 0.0)
        sBlend = b > 0.0 ? std::min(1.0, slack / b) : 1.0;
      else
        sBlend = std::clamp((-b + std::sqrt(b * b + 4.0 * a * slack)) / (2.0 * a), 0.0, 1.0);
    }
    islandA[root] = sBlend;
  }
  for (std::uint32_t node : islandNodes) {
    const std::uint32_t root = islandRoot(node);
    if (!(islandFlag[root] & 1)) continue;
    const float sb = static_cast<float>(islandA[root]);
    if (node < n) {
      v[node] += sb * (nodeVe[node] - v[node]);
    } else if (node < nb) {
      RigidBodyState& body = bodies[node - n];
      body.v += sb * (nodeVe[node] - body.v);
      body.omega += sb * (nodeWe[node] - body.omega);
    } else {
      ProxyRec& pr = proxies[node - nb];
      pr.v += sb * (nodeVe[node] - pr.v);
      pr.omega += sb * (nodeWe[node] - pr.omega);
      ProxyImpulse& im = pr.impulse;
      const ProxyImpulse& ie = proxyImpulseElastic[node - nb];
      im.linear += sb * (ie.linear - im.linear);
      im.angular += sb * (ie.angular - im.angular);
      im.angularAboutOrigin += sb * (ie.angularAboutOrigin - im.angularAboutOrigin);
    }
  }
  for (std::size_t q = 0; q < active.size(); ++q) {
    if (!(islandFlag[contactIsland[q]] & 1)) continue;
    const float sb = static_cast<float>(islandA[contactIsland[q]]);
    ActiveContact& ct = active[q];
    ct.normalImpulse += sb * (contactNormalElastic[q] - ct.normalImpulse);
    ct.frictionImpulse += sb * (contactFrictionElastic[q] - ct.frictionImpulse);
  }
  ++guardedIslands;
}

void ParticleWorld::Impl::velocityPass(float h) {
  // Rigid clusters as bodies: momenta plus this sub-step's impulses.
  const float invH = 1.0f / h;
  for (std::uint32_t k = 0; k < shapes.size(); ++k) {
    if (!isLiveBody(k)) continue;
    RigidBodyState& b = bodies[k];
    measureBody(k);
    Vec3 impulse = Vec3::Zero(), angularImpulse = Vec3::Zero();
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] != k) continue;
      const Vec3 j_i = (mass[i] * invH) * corr[i];
      impulse += j_i;
      angularImpulse += (x[i] - b.c).cross(j_i);
    }
    const float keep = std::max(0.0f, 1.0f - settings.linearDamping * h);
    b.momentum = (b.momentum + b.mass * h * settings.gravity + impulse) * keep;
    b.angularMomentum = (b.angularMomentum + angularImpulse) * keep;
    b.v = b.momentum * b.invMass;
    b.omega = b.invInertia * b.angularMomentum;
  }

  const float threshold = restingSpeed(h);
  auto pointVelocity = [&](std::uint32_t i) -> Vec3 {
    const std::uint32_t r = rigidOf[i];
    if (r == kNone || groups[owner[i]].quarantined) return v[i];
    const RigidBodyState& b = bodies[r];
    return b.v + b.omega.cross(x[i] - b.c);
  };
  auto inverseMassAlong = [&](std::uint32_t i, const Vec3& n) -> float {
    const std::uint32_t r = rigidOf[i];
    if (r == kNone || w[i] <= 0.0f) return w[i];
    const RigidBodyState& b = bodies[r];
    const Vec3 rn = (x[i] - b.c).cross(n);
    return b.invMass + rn.dot(b.invInertia * rn);
  };
  auto applyImpulse = [&](std::uint32_t i, const Vec3& impulse) {
    if (w[i] <= 0.0f) return;
    const std::uint32_t r = rigidOf[i];
    if (r == kNone) {
      v[i] += w[i] * impulse;
      return;
    }
    RigidBodyState& b = bodies[r];
    b.v += b.invMass * impulse;
    b.omega += b.invInertia * (x[i] - b.c).cross(impulse);
  };

  // Approach velocities for restitution: the velocities the bodies had at the start of the
  // sub-step, evaluated at the contact's current point and normal (Mueller et al. 2020, the
  // pre-update velocity v~). With the same point and normal as the impulses below, a single
  // contact with e = 1 then keeps the kinetic energy exactly: the impulse j = -(1 + e) v~_n / w
  // changes it by (e^2 - 1) v~_n^2 / (2 w) <= 0.
  auto pointVelocityBefore = [&](std::uint32_t i) -> Vec3 {
    const std::uint32_t r = rigidOf[i];
    if (r == kNone || groups[owner[i]].quarantined) return vSub[i];
    const RigidBodyState& b = bodies[r];
    return b.vStart + b.omegaStart.cross(x[i] - b.c);
  };
  for (ActiveContact& ct : active) {
    Vec3 rel = pointVelocityBefore(ct.a);
    if (ct.b != kNone) rel -= pointVelocityBefore(ct.b);
    if (ct.proxy != kNone) {
      const ProxyRec& pr = proxies[ct.proxy];
      rel -= pr.vStart + pr.omegaStart.cross(x[ct.a] - pr.pose.position);
    }
    ct.vnBefore = ct.n.dot(rel);
  }

  ++substepCount;
  if (!active.empty()) {
    islandsOfContacts();
    snapshotIslands(h);
    for (ActiveContact& ct : active) {
      if (warmStamp[ct.slot] + 1 != substepCount || std::fabs(ct.vnBefore) > threshold) continue;
      ct.normalImpulse = std::max(warmNormal[ct.slot], -ct.positionImpulse);
      const float limit =
          ct.kineticFriction * std::max(ct.positionImpulse + ct.normalImpulse, 0.0f);
      Vec3 f = warmFriction[ct.slot] - ct.n.dot(warmFriction[ct.slot]) * ct.n;
      if (f.norm() > limit) f *= limit / f.norm();
      ct.frictionImpulse = f;
      const Vec3 impulse = ct.normalImpulse * ct.n + f;
      applyImpulse(ct.a, impulse);
      if (ct.b != kNone) applyImpulse(ct.b, -impulse);
      if (ct.proxy != kNone) proxyImpulse(proxies[ct.proxy], x[ct.a], -impulse);
    }
    auto solve = [&](const std::vector<std::uint8_t>* only, bool elastic) {
      for (int it = 0; it < kMaxVelocityIterations; ++it) {
        float largestChange = 0.0f;
        // Symmetric Gauss-Seidel: alternate the sweep direction, so that no contact order is
        // favoured (one-way sweeps lean a stack toward the side solved first).
        for (std::size_t q = 0; q < active.size(); ++q) {
          const std::size_t index = it % 2 == 0 ? q : active.size() - 1 - q;
          if (only && !(*only)[contactIsland[index]]) continue;
          ActiveContact& ct = active[index];
          const bool pair = ct.b != kNone;
          if (it >= kMinVelocityIterations && rigidOf[ct.a] == kNone &&
              (!pair || rigidOf[ct.b] == kNone) && ct.proxy == kNone)
            continue;
          ProxyRec* body = ct.proxy != kNone ? &proxies[ct.proxy] : nullptr;
          const Vec3 point = x[ct.a];  // see solveContacts
          auto relative = [&] {
            Vec3 other = Vec3::Zero();
            if (pair) other = pointVelocity(ct.b);
            if (body) other = proxyVelocity(*body, point);
            return Vec3(pointVelocity(ct.a) - other);
          };
          auto inverseMass = [&](const Vec3& dir) {
            float other = 0.0f;
            if (pair) other = inverseMassAlong(ct.b, dir);
            if (body) other = proxyInverseMass(*body, point, dir);
            return inverseMassAlong(ct.a, dir) + other;
          };
          auto push = [&](const Vec3& impulse) {
            applyImpulse(ct.a, impulse);
            if (pair) applyImpulse(ct.b, -impulse);
            if (body) proxyImpulse(*body, point, -impulse);
          };
          // Normal: restitution (Mueller et al. 2020). A contact that was clearly separating at
          // the start of the sub-step keeps its normal velocity; slower ones (resting contacts,
          // rounding noise) are set to the target, which takes back any separation speed the
          // position correction gave them.
          if (ct.vnBefore <= threshold) {
            const float target =
                elastic && -ct.vnBefore > threshold ? -ct.restitution * ct.vnBefore : 0.0f;
            const float wn = inverseMass(ct.n);
            if (wn > 0.0f) {
              // Accumulated and clamped: the velocity pass may take back the push of the
              // position correction but never pull (no adhesion).
              const float total = std::max(ct.normalImpulse + (target - ct.n.dot(relative())) / wn,
                                           -ct.positionImpulse);
              push((total - ct.normalImpulse) * ct.n);
              largestChange = std::max(largestChange, std::fabs(total - ct.normalImpulse) * wn);
              ct.normalImpulse = total;
            }
          }
          // Kinetic friction: remove tangential velocity, at most mu_k times the normal impulse.
          const Vec3 vr = relative();
          const Vec3 vt = vr - ct.n.dot(vr) * ct.n;
          const float speed = vt.norm();
          if (speed > 0.0f) {
            const Vec3 t = vt / speed;
            const float wt = inverseMass(t);
            if (wt > 0.0f) {
              const float limit =
                  ct.kineticFriction * std::max(ct.positionImpulse + ct.normalImpulse, 0.0f);
              Vec3 total = ct.frictionImpulse - (speed / wt) * t;
              const float mag = total.norm();
              if (mag > limit) total *= limit / mag;
              push(total - ct.frictionImpulse);
              largestChange = std::max(largestChange, (total - ct.frictionImpulse).norm() * wt);
              ct.frictionImpulse = total;
            }
          }
        }
        if (it + 1 >= kMinVelocityIterations && largestChange < kVelocityTolerance) break;
      }
    };
    solve(nullptr, true);
    guardIslandEnergy(solve);
  }

  for (const ActiveContact& ct : active) {
    warmNormal[ct.slot] = ct.normalImpulse;
    warmFriction[ct.slot] = ct.frictionImpulse;
    warmStamp[ct.slot] = substepCount;
  }

  for (std::uint32_t k = 0; k < shapes.size(); ++k) {
    if (!isLiveBody(k)) continue;
    RigidBodyState& b = bodies[k];
    const ShapeC& s = shapes[k];
    for (std::uint32_t j = s.members.first; j < s.members.end(); ++j) {
      const std::uint32_t i = shapeIdx[j];
      if (rigidOf[i] == k) v[i] = b.v + b.omega.cross(x[i] - b.c);
    }
    b.momentum = b.mass * b.v;
    b.angularMomentum = b.inertia * b.omega;
  }
}

void ParticleWorld::Impl::substep(float h) {
  predict(h);
  solveDistances(h);
  solveVolumes(h);
  solveAttachments(h);
  solveProxyAttachments(h);
  solveGenerals(h);
  solveShapes();
  solveContacts(h);
  updateVelocities(h);
  velocityPass(h);
}

void ParticleWorld::Impl::quarantineNonFinite() {
  for (std::uint32_t gi = 0; gi < groups.size(); ++gi) {
    GroupRec& g = groups[gi];
    bool ok = true;
    for (std::uint32_t i = g.particles.first; i < g.particles.end() && ok; ++i)
      ok = x[i].allFinite() && v[i].allFinite();
    if (ok) continue;
    for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
      x[i] = xStart[i];
      xPrev[i] = xStart[i];
      v[i] = Vec3::Zero();
      w[i] = 0.0f;
      hotDirty = true;
    }
    g.quarantined = true;
    untrack(g);
    report.quarantined.push_back(handleOf(gi));
  }
  // A quarantined group is frozen: make sure its lambdas are finite too.
  for (DistanceC& d : distances)
    if (!std::isfinite(d.lambda)) d.lambda = 0.0f;
}

// ---------------------------------------------------------------------------------------------
// Public interface

ParticleWorld::ParticleWorld(const WorldSettings& s) : impl_(std::make_unique<Impl>()) {
  requireFinite("WorldSettings.gravity", s.gravity);
  if (s.substeps < 1) fail("WorldSettings.substeps must be >= 1, got ", s.substeps);
  requireNonNegative("WorldSettings.linearDamping", s.linearDamping);
  requireNonNegative("WorldSettings.restitutionThresholdFactor", s.restitutionThresholdFactor);
  requireNonNegative("WorldSettings.contactMargin", s.contactMargin);
  requireNonNegative("WorldSettings.preStabilizationTolerance", s.preStabilizationTolerance);
  if (s.preStabilizationIterations < 0)
    fail("WorldSettings.preStabilizationIterations must be >= 0, got ",
         s.preStabilizationIterations);
  impl_->settings = s;
}

ParticleWorld::~ParticleWorld() = default;
ParticleWorld::ParticleWorld(ParticleWorld&&) noexcept = default;
ParticleWorld& ParticleWorld::operator=(ParticleWorld&&) noexcept = default;

const WorldSettings& ParticleWorld::settings() const {
  return impl_->settings;
}

GroupHandle ParticleWorld::addGroup(const GroupDef& def) {
  return impl_->add(def);
}
void ParticleWorld::removeGroup(GroupHandle g) {
  impl_->remove(g);
}

bool ParticleWorld::contains(GroupHandle g) const {
  return g.index < impl_->slots.size() && impl_->slots[g.index].dense != kNone &&
         impl_->slots[g.index].generation == g.generation;
}

std::vector<GroupHandle> ParticleWorld::groups() const {
  std::vector<GroupHandle> out;
  out.reserve(impl_->groups.size());
  for (std::uint32_t k = 0; k < impl_->groups.size(); ++k) out.push_back(impl_->handleOf(k));
  return out;
}

ColliderHandle ParticleWorld::addCollider(const Collider& c) {
  impl_->validateCollider(c);
  Collider stored = c;
  stored.normal.normalize();
  stored.pose.orientation.normalize();
  std::uint32_t index;
  if (!impl_->freeColliders.empty()) {
    index = impl_->freeColliders.back();
    impl_->freeColliders.pop_back();
  } else {
    index = static_cast<std::uint32_t>(impl_->colliders.size());
    impl_->colliders.push_back({});
  }
  ColliderRec& rec = impl_->colliders[index];
  rec.collider = stored;
  rec.alive = true;
  return {index, rec.generation};
}

void ParticleWorld::removeCollider(ColliderHandle c) {
  ColliderRec& rec = impl_->colliderRec(c);
  rec.alive = false;
  ++rec.generation;
  impl_->freeColliders.push_back(c.index);
}

void ParticleWorld::setColliderPose(ColliderHandle c, const Pose& pose) {
  ColliderRec& rec = impl_->colliderRec(c);
  Collider moved = rec.collider;
  moved.pose = pose;
  impl_->validateCollider(moved);
  moved.pose.orientation.normalize();
  rec.collider = moved;
}

ProxyHandle ParticleWorld::addRigidProxy(const RigidProxyDef& def) {
  Impl& m = *impl_;
  if (def.shapes.empty()) fail("RigidProxyDef.shapes must not be empty");
  for (const Collider& c : def.shapes) m.validateCollider(c);
  if (!(std::isfinite(def.mass) && def.mass >= 0.0f))
    fail("RigidProxyDef.mass must be finite and >= 0 (0: kinematic), got ", def.mass);
  if (def.mass > 0.0f)
    for (int k = 0; k < 3; ++k) requirePositive("RigidProxyDef.inertia", def.inertia[k]);
  requireFinite("RigidProxyDef.pose.position", def.pose.position);
  if (!def.pose.orientation.coeffs().allFinite() || def.pose.orientation.norm() < 1e-6f)
    fail("RigidProxyDef.pose.orientation must be a finite non-zero quaternion");
  requireFinite("RigidProxyDef.linearVelocity", def.linearVelocity);
  requireFinite("RigidProxyDef.angularVelocity", def.angularVelocity);
  std::uint32_t index;
  if (!m.freeProxies.empty()) {
    index = m.freeProxies.back();
    m.freeProxies.pop_back();
  } else {
    index = static_cast<std::uint32_t>(m.proxies.size());
    m.proxies.push_back({});
  }
  ProxyRec& pr = m.proxies[index];
  pr.shapes = def.shapes;
  for (Collider& c : pr.shapes) {
    c.normal.normalize();
    c.pose.orientation.normalize();
    for (Eigen::Vector4f& plane : c.planes) plane /= plane.head<3>().norm();
  }
  pr.pose = {def.pose.position, def.pose.orientation.normalized()};
  pr.posePrev = pr.pose;
  pr.v = def.linearVelocity;
  pr.omega = def.angularVelocity;
  pr.invMass = pr.invMassBase = def.mass > 0.0f ? 1.0f / def.mass : 0.0f;
  pr.invInertiaLocal = pr.invInertiaBase =
      def.mass > 0.0f ? Vec3(def.inertia.cwiseInverse()) : Vec3::Zero();
  pr.material = def.material;
  pr.impulse = ProxyImpulse{};
  pr.alive = true;
  m.updateProxyInertia(pr);
  return {index, pr.generation};
}

void ParticleWorld::removeRigidProxy(ProxyHandle p) {
  Impl& m = *impl_;
  ProxyRec& pr = m.proxyRec(p);
  m.active.clear();
  std::erase_if(m.proxyAttachments, [&](const ProxyAttachC& a) { return a.proxy == p.index; });
  pr.alive = false;
  pr.shapes.clear();
  ++pr.generation;
  m.freeProxies.push_back(p.index);
}

void ParticleWorld::setRigidProxyState(ProxyHandle p, const Pose& pose, const Vec3& v,
                                       const Vec3& omega) {
  ProxyRec& pr = impl_->proxyRec(p);
  requireFinite("setRigidProxyState: pose.position", pose.position);
  if (!pose.orientation.coeffs().allFinite() || pose.orientation.norm() < 1e-6f)
    fail("setRigidProxyState: pose.orientation must be a finite non-zero quaternion");
  requireFinite("setRigidProxyState: linearVelocity", v);
  requireFinite("setRigidProxyState: angularVelocity", omega);
  pr.pose = {pose.position, pose.orientation.normalized()};
  pr.posePrev = pr.pose;
  pr.v = v;
  pr.omega = omega;
  impl_->updateProxyInertia(pr);
}

void ParticleWorld::setRigidProxyMassScale(ProxyHandle p, float scale) {
  ProxyRec& pr = impl_->proxyRec(p);
  if (!(std::isfinite(scale) && scale >= 1.0f))
    fail("setRigidProxyMassScale: scale must be finite and >= 1, got ", scale);
  pr.invMass = pr.invMassBase / scale;
  pr.invInertiaLocal = pr.invInertiaBase / scale;
  impl_->updateProxyInertia(pr);
}

std::uint32_t ParticleWorld::contactCount(GroupHandle g) const {
  const Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  std::uint32_t count = 0;
  for (const ActiveContact& c : m.active)
    count += (m.owner[c.a] == dense || (c.b != kNone && m.owner[c.b] == dense)) ? 1u : 0u;
  return count;
}

ProxyImpulse ParticleWorld::rigidProxyImpulse(ProxyHandle p) const {
  return impl_->proxyRec(p).impulse;
}
Pose ParticleWorld::rigidProxyPose(ProxyHandle p) const {
  return impl_->proxyRec(p).pose;
}
Vec3 ParticleWorld::rigidProxyLinearVelocity(ProxyHandle p) const {
  return impl_->proxyRec(p).v;
}
Vec3 ParticleWorld::rigidProxyAngularVelocity(ProxyHandle p) const {
  return impl_->proxyRec(p).omega;
}

void ParticleWorld::attachToProxy(GroupHandle g, std::uint32_t particle, ProxyHandle p,
                                  const Vec3& localPoint, float compliance) {
  Impl& m = *impl_;
  const std::uint32_t dense = m.denseOf(g);
  m.proxyRec(p);  // validates
  const GroupRec& rec = m.groups[dense];
  if (particle >= rec.particles.count)
    fail("attachToProxy: particle ", particle, " is out of range (the group has ",
         rec.particles.count, ")");
  requireFinite("attachToProxy: localPoint", localPoint);
  requireNonNegative("attachToProxy: compliance", compliance);
  m.proxyAttachments.push_back(
      {rec.particles.first + particle, p.index, dense, localPoint, compliance, 0.0f});
}

const StepReport& ParticleWorld::step(float dt) {
  // Below a microsecond, h^-2 in the XPBD terms overflows single precision's useful range.
  if (!(std::isfinite(dt) && dt >= 1e-6f))
    fail("step(dt): dt must be finite and >= 1e-6 s, got ", dt);
  Impl& m = *impl_;
  m.report.quarantined.clear();
  const std::uint64_t guardedBefore = m.guardedIslands;
  m.broken.clear();
  for (ProxyRec& pr : m.proxies) {
    pr.impulse = ProxyImpulse{};
    m.updateProxyInertia(pr);
  }
  std::copy(m.x.begin(), m.x.end(), m.xStart.begin());
  std::copy(m.v.begin(), m.v.end(), m.vStart.begin());
  const float h = dt / static_cast<float>(m.settings.substeps);
  m.lastH = h;
  m.findCandidates(dt);
  m.preStabilize();
  for (int s = 0; s < m.settings.substeps; ++s) m.substep(h);
  for (std::size_t k = 0; k < m.distanceHot.size(); ++k)
    m.distances[k].lambda = m.distanceHot[k].lambda;
  m.quarantineNonFinite();
  m.report.brokenLinks = std::span<const BrokenLink>(m.broken.data(), m.broken.size());
  m.report.particleContacts = static_cast<std::uint32_t>(m.pairs.size());
  std::uint32_t colliderContacts = 0;
  for (const ActiveContact& c : m.active) colliderContacts += c.b == kNone ? 1u : 0u;
  m.report.colliderContacts = colliderContacts;
  m.report.energyGuardedIslands = static_cast<std::uint32_t>(m.guardedIslands - guardedBefore);
  return m.report;
}

std::uint32_t ParticleWorld::particleCount(GroupHandle g) const {
  return impl_->group(g).particles.count;
}
std::uint32_t ParticleWorld::particleCount() const {
  return static_cast<std::uint32_t>(impl_->x.size());
}

std::span<const Vec3> ParticleWorld::positions(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->x.data() + r.first, r.count};
}
std::span<const Vec3> ParticleWorld::velocities(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->v.data() + r.first, r.count};
}
std::span<const float> ParticleWorld::masses(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->mass.data() + r.first, r.count};
}
std::span<const float> ParticleWorld::inverseMasses(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->w.data() + r.first, r.count};
}
std::span<const float> ParticleWorld::radii(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  return {impl_->radius.data() + r.first, r.count};
}

void ParticleWorld::setPositions(GroupHandle g, std::span<const Vec3> x) {
  GroupRec& rec = impl_->group(g);
  if (x.size() != rec.particles.count)
    fail("setPositions: got ", x.size(), " positions for a group of ", rec.particles.count);
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!x[i].allFinite()) fail("setPositions: x[", i, "] must be finite, got ", detail::str(x[i]));
  for (std::uint32_t k = 0; k < rec.particles.count; ++k) {
    const std::uint32_t i = rec.particles.first + k;
    impl_->x[i] = x[k];
    impl_->xPrev[i] = x[k];
    impl_->w[i] = impl_->invMass[i];
    impl_->hotDirty = true;
  }
  rec.quarantined = false;
  impl_->untrack(rec);
}

void ParticleWorld::setVelocities(GroupHandle g, std::span<const Vec3> v) {
  GroupRec& rec = impl_->group(g);
  if (v.size() != rec.particles.count)
    fail("setVelocities: got ", v.size(), " velocities for a group of ", rec.particles.count);
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!v[i].allFinite())
      fail("setVelocities: v[", i, "] must be finite, got ", detail::str(v[i]));
  for (std::uint32_t k = 0; k < rec.particles.count; ++k) {
    const std::uint32_t i = rec.particles.first + k;
    impl_->w[i] = impl_->invMass[i];
    impl_->hotDirty = true;
    impl_->v[i] = impl_->w[i] > 0.0f ? v[k] : Vec3::Zero();
  }
  rec.quarantined = false;
  impl_->untrack(rec);
}

void ParticleWorld::applyImpulse(GroupHandle g, std::uint32_t particle, const Vec3& impulse) {
  const GroupRec& rec = impl_->group(g);
  if (particle >= rec.particles.count)
    fail("applyImpulse: particle ", particle, " is out of range (the group has ",
         rec.particles.count, ")");
  requireFinite("applyImpulse: impulse", impulse);
  const std::uint32_t i = rec.particles.first + particle;
  impl_->v[i] += impl_->w[i] * impulse;
  impl_->untrack(rec);
}

void ParticleWorld::setAttachmentTarget(GroupHandle g, std::uint32_t attachment,
                                        const Vec3& target) {
  const GroupRec& rec = impl_->group(g);
  if (attachment >= rec.attachments.count)
    fail("setAttachmentTarget: attachment ", attachment, " is out of range (the group has ",
         rec.attachments.count, ")");
  requireFinite("setAttachmentTarget: target", target);
  impl_->attachments[rec.attachments.first + attachment].target = target;
}

bool ParticleWorld::isQuarantined(GroupHandle g) const {
  return impl_->group(g).quarantined;
}

float ParticleWorld::mass(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  float m = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i) m += impl_->mass[i];
  return m;
}

Vec3 ParticleWorld::centerOfMass(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Vec3 c = Vec3::Zero();
  float m = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    c += impl_->mass[i] * impl_->x[i];
    m += impl_->mass[i];
  }
  return c / m;
}

Vec3 ParticleWorld::linearMomentum(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Vec3 p = Vec3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) p += impl_->mass[i] * impl_->v[i];
  return p;
}

Vec3 ParticleWorld::angularMomentum(GroupHandle g, const Vec3& about) const {
  const Range r = impl_->group(g).particles;
  Vec3 l = Vec3::Zero();
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) l += impl_->mass[i] * (impl_->x[i] - about).cross(impl_->v[i]);
  return l;
}

Vec3 ParticleWorld::angularMomentum(GroupHandle g) const {
  return angularMomentum(g, centerOfMass(g));
}

float ParticleWorld::kineticEnergy(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  float e = 0.0f;
  for (std::uint32_t i = r.first; i < r.end(); ++i)
    if (impl_->w[i] > 0.0f) e += 0.5f * impl_->mass[i] * impl_->v[i].squaredNorm();
  return e;
}

double ParticleWorld::elasticEnergy(GroupHandle g) const {
  const GroupRec& rec = impl_->group(g);
  double e = 0.0;
  for (std::uint32_t k = rec.distances.first; k < rec.distances.end(); ++k) {
    const DistanceC& d = impl_->distances[k];
    if (d.broken || !(d.compliance > 0.0f)) continue;
    const float c = (impl_->x[d.a] - impl_->x[d.b]).norm() - d.rest;
    if ((d.kind == DistanceKind::AtMost && c <= 0.0f) ||
        (d.kind == DistanceKind::AtLeast && c >= 0.0f))
      continue;
    e += 0.5 * double(c) * double(c) / double(d.compliance);
  }
  return e;
}

Aabb ParticleWorld::bounds(GroupHandle g) const {
  const Range r = impl_->group(g).particles;
  Aabb box;
  for (std::uint32_t i = r.first; i < r.end(); ++i) {
    const Vec3 rad = Vec3::Constant(impl_->radius[i]);
    box.min = box.min.cwiseMin(impl_->x[i] - rad);
    box.max = box.max.cwiseMax(impl_->x[i] + rad);
  }
  return box;
}

float ParticleWorld::distanceForce(GroupHandle g, std::uint32_t constraint) const {
  const GroupRec& rec = impl_->group(g);
  if (constraint >= rec.distances.count)
    fail("distanceForce: constraint ", constraint, " is out of range (the group has ",
         rec.distances.count, ")");
  return std::fabs(impl_->distances[impl_->distanceSlot[rec.distances.first + constraint]].lambda) /
         (impl_->lastH * impl_->lastH);
}

bool ParticleWorld::isBroken(GroupHandle g, std::uint32_t constraint) const {
  const GroupRec& rec = impl_->group(g);
  if (constraint >= rec.distances.count)
    fail("isBroken: constraint ", constraint, " is out of range (the group has ",
         rec.distances.count, ")");
  return impl_->distances[impl_->distanceSlot[rec.distances.first + constraint]].broken;
}

Quat ParticleWorld::shapeMatchRotation(GroupHandle g, std::uint32_t cluster) const {
  const GroupRec& rec = impl_->group(g);
  if (cluster >= rec.shapes.count)
    fail("shapeMatchRotation: cluster ", cluster, " is out of range (the group has ",
         rec.shapes.count, ")");
  return impl_->shapes[rec.shapes.first + cluster].q;
}

float ParticleWorld::shapeMatchResidual(GroupHandle g, std::uint32_t cluster) const {
  const GroupRec& rec = impl_->group(g);
  if (cluster >= rec.shapes.count)
    fail("shapeMatchResidual: cluster ", cluster, " is out of range (the group has ",
         rec.shapes.count, ")");
  const Impl& m = *impl_;
  const ShapeC& s = m.shapes[rec.shapes.first + cluster];
  Vec3 c = Vec3::Zero();
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k)
    c += m.mass[m.shapeIdx[k]] * m.x[m.shapeIdx[k]];
  c /= s.mass;
  Mat3 a = Mat3::Zero();
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k)
    a += (m.mass[m.shapeIdx[k]] * (m.x[m.shapeIdx[k]] - c)) * m.shapeRest[k].transpose();
  Quat q = s.q;
  extractRotation(a, q, 50);
  const Mat3 r = q.toRotationMatrix();
  float residual = 0.0f;
  for (std::uint32_t k = s.members.first; k < s.members.end(); ++k) {
    const std::uint32_t i = m.shapeIdx[k];
    residual += m.mass[i] * (m.x[i] - (c + r * m.shapeRest[k])).squaredNorm();
  }
  return residual;
}

}  // namespace chimera::pbd
