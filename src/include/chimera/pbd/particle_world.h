#pragma once
/// The XPBD particle world: particles in groups (a group is what a body becomes), constraints
/// inside groups, static colliders, particle-particle contacts between groups, sub-stepping.
///
/// One step of length dt is split into `substeps` sub-steps of length h = dt / substeps, each
/// with a single constraint iteration (Macklin et al., "Small Steps in Physics Simulation",
/// SCA 2019). Per sub-step: predict (exact for constant acceleration), project internal
/// constraints, shape matching, contacts with position-level friction, update velocities,
/// velocity pass (restitution). Group additions and removals happen between steps only.

#include <chimera/pbd/collider.h>
#include <chimera/pbd/error.h>
#include <chimera/pbd/handle.h>
#include <chimera/pbd/projections.h>
#include <chimera/pbd/task_system.h>
#include <chimera/pbd/types.h>

#include <functional>
#include <memory>
#include <span>
#include <vector>

namespace chimera::pbd {

/// Stable handles (chimera/pbd/handle.h): index + generation, default-constructed = invalid,
/// a handle of a removed object is detected as stale, never dereferenced.
using GroupHandle = Handle<struct GroupTag>;
using ColliderHandle = Handle<struct ColliderTag>;
using ProxyHandle = Handle<struct ProxyTag>;
using BodyJointHandle = Handle<struct BodyJointTag>;

/// A rigid body the particles touch both ways: a snapshot of a body simulated elsewhere (a
/// Bullet body, for HybridWorld), refreshed by the owner before each step. During the step it
/// moves with its velocities, and every particle contact acts on it through its generalised
/// inverse mass 1/M + (r x n)^T I^-1 (r x n) (Mueller et al. 2020), changing its velocities for
/// the following sub-steps. The impulses the particles exerted are summed for the owner to
/// apply to the real body after the step, so particle + body momentum is conserved.
struct RigidProxyDef {
  /// Its shapes, each posed in the body frame (origin at the centre of mass): one for a simple
  /// body, several for a compound.
  std::vector<Collider> shapes;
  float mass = 1.0f;                    ///< kg, > 0; or 0 for a kinematic body.
  Vec3 inertia = Vec3::Ones();          ///< Principal inertia in the body frame, kg m^2, > 0.
  Pose pose;                            ///< Centre of mass and orientation.
  Vec3 linearVelocity = Vec3::Zero();   ///< m/s.
  Vec3 angularVelocity = Vec3::Zero();  ///< rad/s, world frame.
  Material material;
  /// Which groups it collides with (the shapes' own Collider::filter is not read).
  CollisionFilter filter;
  /// Who owns the proxy, for setIgnoredPairs (~0u: no owner).
  std::uint32_t owner = ~0u;
  /// A sensor: particles overlapping its shapes are reported (ContactSummary::sensor) and
  /// neither side gets a contact response.
  bool sensor = false;
};

/// What the particles did to a proxy during the last step.
struct ProxyImpulse {
  Vec3 linear = Vec3::Zero();   ///< N s.
  Vec3 angular = Vec3::Zero();  ///< N m s about the centre of mass at the time of each impulse.
  /// N m s about the world origin: sum of p_k x J_k over the impulses J_k at points p_k. With it
  /// the owner can apply exactly the angular impulse the particles exerted about the body's
  /// centre of mass wherever that is at the end of the step: angularAboutOrigin - c x linear.
  Vec3 angularAboutOrigin = Vec3::Zero();
};

/// What a body joint holds (src/README.md, "Body joints").
enum class BodyJointKind : std::uint8_t {
  Point,  ///< Ball and socket: the two frames' origins coincide.
  Hinge,  ///< The origins coincide and the frames' z axes stay aligned; optional angle limits.
  Fixed   ///< The two frames coincide (origin and orientation).
};

/// One end of a body joint: a group moved as a rigid body (its best-fit frame), a rigid proxy,
/// or the world (neither set).
struct BodyJointEnd {
  GroupHandle group;  ///< A group: the joint moves all its particles rigidly.
  ProxyHandle proxy;  ///< Or a rigid proxy (two-way: the owner gets the impulses).
  /// The joint frame in the end's frame: a group's body frame (the frame of `restShape`), a
  /// proxy's body frame (centre of mass, orientation), or world coordinates.
  Pose frame;
  /// Group ends: each particle's position in the body frame (mass centre at the origin), as
  /// many as the group has. The body frame is the best rigid fit of the particles to it,
  /// recomputed every sub-step (warm-started from `orientation`). Empty: the group's current
  /// positions relative to their mass centre, world axes (the body frame is the world's now).
  std::vector<Vec3> restShape;
  /// Group ends: the body frame's current orientation (warm start of the first fit).
  Quat orientation = Quat::Identity();
};

/// A joint between two ends, solved once per sub-step after the proxy attachments as rigid
/// body constraints with generalised inverse masses (Mueller et al. 2020).
struct BodyJointDef {
  BodyJointKind kind = BodyJointKind::Point;
  BodyJointEnd a, b;
  /// Hinge limits on hingeAngle (rad), when `limited`: lower <= upper, in [-pi, pi].
  bool limited = false;
  float lower = 0.0f, upper = 0.0f;
  float compliance = 0.0f;  ///< m/N and rad/(N m), >= 0, of every part of the joint.
};

/// How far a body joint is from holding (bodyJointResidual).
struct BodyJointResidual {
  float position = 0.0f;  ///< |origin of a's frame - origin of b's frame|, m.
  /// rad: Hinge, the angle between the z axes; Fixed, the angle of the relative rotation of
  /// the frames; Point: 0.
  float angle = 0.0f;
  /// Hinge: the angle of the frames about a's z axis, atan2(y_b . x_a, y_b . y_a) (Bullet's
  /// btHingeConstraint::getHingeAngle), rad.
  float hingeAngle = 0.0f;
};

/// One particle of a group definition.
struct ParticleDef {
  Vec3 position = Vec3::Zero();  ///< m, world space.
  Vec3 velocity = Vec3::Zero();  ///< m/s.
  float mass = 1.0f;             ///< kg, finite and > 0 (also for pinned particles).
  float radius = 0.05f;          ///< m, finite and > 0: collision radius.
  bool pinned = false;           ///< Kinematic: inverse mass 0, moved only by the user.
};

/// A distance constraint between particles `a` and `b` (indices within the group).
struct DistanceDef {
  std::uint32_t a = 0, b = 0;
  float restLength = -1.0f;  ///< m; negative: the particles' distance in the definition.
  DistanceKind kind = DistanceKind::Equal;
  float compliance = 0.0f;  ///< m/N (inverse stiffness); 0 = hard.
  /// Breaks (stops acting, reported once) when the force |lambda|/h^2 exceeds this, N.
  float breakForce = std::numeric_limits<float>::infinity();
  /// Breaks when |length - rest| / rest exceeds this (dimensionless).
  float breakStrain = std::numeric_limits<float>::infinity();
};

/// A shape-matching cluster over some particles of the group (all when `particles` is empty).
/// Rest shape: the particles' positions in the definition. Goal g_i = c + R q_i (Mueller et al.
/// 2005); particles move toward their goal by `stiffness` per sub-step (1: exactly rigid).
struct ShapeMatchDef {
  std::vector<std::uint32_t> particles;
  float stiffness = 1.0f;  ///< In (0, 1].
};

/// Tetrahedral volume constraint C = V(x) - V0 over four particles of the group.
struct VolumeDef {
  std::uint32_t p[4] = {0, 0, 0, 0};
  float restVolume = std::numeric_limits<float>::quiet_NaN();  ///< m^3; NaN: from definition.
  float compliance = 0.0f;                                     ///< m^3/N... per unit volume.
};

/// Attaches a particle to a kinematic world-space target: C = |x - target| = 0.
struct AttachmentDef {
  std::uint32_t particle = 0;
  Vec3 target = Vec3::Zero();
  float compliance = 0.0f;  ///< m/N.
};

/// A user-defined constraint: `evaluate` returns C(x) and writes grad_i C into `grad` (same
/// length as `particles`). Solved by the general mass-weighted rule (projections.h).
struct GeneralDef {
  std::vector<std::uint32_t> particles;
  std::function<float(std::span<const Vec3> x, std::span<Vec3> grad)> evaluate;
  bool inequality = false;  ///< C >= 0 instead of C = 0.
  float compliance = 0.0f;
};

/// Everything that makes a group. Indices in constraints refer to `particles`.
struct GroupDef {
  std::vector<ParticleDef> particles;
  std::vector<DistanceDef> distances;
  std::vector<ShapeMatchDef> shapeMatches;
  std::vector<VolumeDef> volumes;
  std::vector<AttachmentDef> attachments;
  std::vector<GeneralDef> generals;
  Material material;
  /// Particles of the same group never collide with each other; other groups' particles do,
  /// unless this is false.
  bool collideWithGroups = true;
  /// Contacts with the static colliders (addCollider); independent of collideWithProxies.
  bool collideWithColliders = true;
  /// Contacts with the kinematic proxies of rigid bodies (addProxy); independent of
  /// collideWithColliders.
  bool collideWithProxies = true;
  /// Which other groups, colliders and proxies it collides with (CollisionFilter::collides),
  /// on top of the three switches above.
  CollisionFilter filter;
  /// Who owns the group, for setIgnoredPairs (~0u: no owner, never in an ignored pair).
  std::uint32_t owner = ~0u;
  /// A sensor: its particles' overlaps with other groups, colliders and proxies are reported
  /// (ContactSummary::sensor) and get no contact response on either side.
  bool sensor = false;
};

/// World configuration.
struct WorldSettings {
  Vec3 gravity = Vec3(0.0f, -9.81f, 0.0f);  ///< m/s^2.
  int substeps = 10;                        ///< Sub-steps per step, >= 1.
  float linearDamping = 0.0f;               ///< 1/s: velocities scaled by max(0, 1 - damping * h).
  /// Normal speeds below this times |g| h bounce with no restitution (resting contacts stay
  /// quiet; Mueller et al. 2020 use 2 |g| h).
  float restitutionThresholdFactor = 2.0f;
  /// Extra distance (m) at which particle pairs become contact candidates, besides |v| dt.
  float contactMargin = 0.01f;
  /// Most iterations of overlap resolution before each step (moves positions without adding
  /// velocity, alternating with shape matching so rigid clusters leave overlaps whole, until
  /// the deepest overlap is below `preStabilizationTolerance`). Overlapping starts separate
  /// without gaining energy.
  int preStabilizationIterations = 32;
  /// m: overlap depth at which pre-stabilisation stops (resting contacts sit below it).
  float preStabilizationTolerance = 1e-4f;
  /// Speed clamp against tunnelling, in particle radii per sub-step, >= 0 (0: off): at the start
  /// of each sub-step a free particle faster than maxSubstepTravel r / h, and a rigid cluster
  /// whose centre is faster than maxSubstepTravel (its smallest radius) / h, are slowed to that
  /// speed, so no particle moves more than its radius into a static shape or a proxy before the
  /// sub-step's contacts see it (src/README.md, "Tunnelling"). Only removes kinetic energy, and
  /// also from bodies that hit nothing: off by default (a 10 kg ball of 2.2 cm particles
  /// thrown at 16 m/s lost 397 J in its first step at 1 radius per sub-step); 1 is the value
  /// that stops a particle before a thin plate.
  float maxSubstepTravel = 0.0f;
  /// Aggregate each step's contacts per touching pair into StepReport::contacts (src/README.md,
  /// "Contact summaries"): O(contacts) per sub-step, off by default.
  bool contactSummaries = false;
  /// Threads of the world's built-in ThreadPool, in [1, 256] (src/README.md, "Threads"): 1
  /// runs everything on the calling thread. The step's result does not depend on it (bit for
  /// bit): only loops whose chunks write disjoint data run in parallel, cut into chunks that do
  /// not depend on the thread count. Ignored while a JobSystem is set (setJobSystem).
  int threads = 1;
};

/// What kind of thing a group touched (ContactSummary).
enum class ContactOther : std::uint8_t {
  Group,     ///< Another group's particles (ContactSummary::otherGroup).
  Collider,  ///< A static collider (ContactSummary::collider).
  Proxy      ///< A rigid proxy (ContactSummary::proxy).
};

/// One touching pair of the last step (WorldSettings::contactSummaries): a group and another
/// group, a collider or a proxy. Pairs of groups appear once, with `group` the one added first
/// (lower dense index at the time of the step).
struct ContactSummary {
  GroupHandle group;
  ContactOther kind = ContactOther::Group;
  GroupHandle otherGroup;   ///< kind == Group.
  ColliderHandle collider;  ///< kind == Collider.
  ProxyHandle proxy;        ///< kind == Proxy.
  /// Total normal impulse on `group` from the other side over the step, N s (position-level
  /// share plus velocity pass, every contact of every sub-step; 0 for a sensor).
  float normalImpulse = 0.0f;
  /// The whole contact impulse on `group` as a vector, normal and friction (position-level
  /// static friction and the velocity pass's), N s: the momentum the pair gave it this step.
  /// Its normal part is shorter than normalImpulse where normals differ (particle lattices also
  /// touch along diagonals, where friction carries part of a load).
  Vec3 impulse = Vec3::Zero();
  float depth = 0.0f;           ///< Deepest penetration of any contact, m.
  Vec3 point = Vec3::Zero();    ///< The deepest contact's point (surface of the particle), m.
  Vec3 normal = Vec3::UnitY();  ///< Its unit normal, from the other side into `group`.
  std::uint32_t contacts = 0;   ///< Most particle contacts of the pair in one sub-step.
  /// An overlap with (or of) a sensor, measured at the end of the step: no response.
  bool sensor = false;
  /// GroupDef::owner of `group`, and of `otherGroup` or RigidProxyDef::owner of `proxy` (~0u
  /// for a collider): what the owner's world calls the two sides.
  std::uint32_t owner = ~0u, otherOwner = ~0u;
};

/// A distance constraint that broke during the last step.
struct BrokenLink {
  GroupHandle group;
  std::uint32_t constraint;  ///< Index of the DistanceDef in the group's definition.
  std::uint32_t a, b;        ///< Particle indices within the group.
  float force;               ///< |lambda| / h^2 when it broke, N.
  float strain;              ///< |length - rest| / rest when it broke.
};

/// What a step found. The step never throws.
struct StepReport {
  /// Groups whose state turned non-finite during the step: they were restored to their state
  /// at the start of the step, their velocities zeroed, and they are frozen (quarantined) until
  /// the user sets their state again or removes them.
  std::vector<GroupHandle> quarantined;
  std::span<const BrokenLink> brokenLinks;
  std::uint32_t particleContacts = 0;  ///< Particle-particle candidate pairs this step.
  std::uint32_t colliderContacts = 0;  ///< Particle-collider contacts in the last sub-step.
  /// Contact islands (summed over the sub-steps) whose restitution the velocity pass scaled
  /// back because the Newton law would have raised their kinetic energy (see src/README.md,
  /// "Energy"). Zero in most steps; a diagnostic, not an error.
  std::uint32_t energyGuardedIslands = 0;
  /// Touching pairs of the step (WorldSettings::contactSummaries; empty when off), ordered by
  /// group, then kind (Group, Collider, Proxy), then the other side's index. Valid until the
  /// next step.
  std::span<const ContactSummary> contacts;
};

/// Heap bytes a ParticleWorld holds, by kind of storage: the capacity (not the size) of every
/// array times its element size, so reserved room counts. Triangle meshes of colliders (shared
/// with the caller) and the thread pool's workers are not counted.
struct MemoryUsage {
  std::size_t particles = 0;    ///< Per-particle attributes (positions, velocities, masses, ...).
  std::size_t constraints = 0;  ///< Constraints, shape members, groups, colliders, proxies, joints.
  /// Contact storage: candidates, active contacts, warm starts, the spatial hash, the energy
  /// guard's islands and node velocities, pre-stabilisation and contact summaries.
  std::size_t contacts = 0;
  std::size_t other = 0;  ///< The rest of the step scratch: the sweep copy, caches, the report.
  std::size_t total() const { return particles + constraints + contacts + other; }
};

/// What a group carries from one step to the next besides its positions and velocities
/// (HybridWorld's snapshots read and restore it): the state a rebuilt group would otherwise
/// start without.
struct GroupCarry {
  /// Per distance constraint, in definition order: 1 when it has broken.
  std::vector<std::uint8_t> broken;
  /// Per shape-matching cluster: the rotation of its last fit (the next fit's warm start).
  std::vector<Quat> rotations;
  /// Per shape-matching cluster: 1 when the solver carries a rigid cluster's momenta from
  /// sub-step to sub-step (src/README.md, "Rigid clusters"), with those momenta (kg m/s, and
  /// kg m^2/s about the cluster's centre of mass); 0: they are re-derived from the velocities.
  std::vector<std::uint8_t> tracked;
  std::vector<Vec3> momentum, angularMomentum;
  /// Frozen after a non-finite step (isQuarantined).
  bool quarantined = false;
};

/// The particle world. Not thread-safe: call it from one thread at a time. step() runs its
/// parallel loops on WorldSettings::threads threads of its own pool, or on a game's JobSystem
/// (setJobSystem); deterministic either way: the same calls give bit-identical results, for any
/// thread count.
class ParticleWorld {
 public:
  /// Throws chimera::Error on invalid settings (non-finite gravity, substeps < 1, ...).
  explicit ParticleWorld(const WorldSettings& settings = {});
  ~ParticleWorld();
  ParticleWorld(ParticleWorld&&) noexcept;
  ParticleWorld& operator=(ParticleWorld&&) noexcept;
  ParticleWorld(const ParticleWorld&) = delete;
  ParticleWorld& operator=(const ParticleWorld&) = delete;

  const WorldSettings& settings() const;

  /// Runs the step's parallel loops on `jobs` (a game's job system) instead of the built-in
  /// pool; nullptr goes back to the pool (WorldSettings::threads). Not owned: it must outlive
  /// its use by the world (until set to nullptr or the world is destroyed). Results are the
  /// same bits as with the pool.
  void setJobSystem(JobSystem* jobs);
  /// The job system step() uses: the one set, else the built-in pool, else nullptr (threads 1).
  JobSystem* jobSystem() const;

  // ---- structure (between steps only) ----

  /// Adds a group. Validates everything (finite values, positive masses and radii, indices in
  /// range, non-degenerate constraints); throws chimera::Error naming the field and value, and
  /// leaves the world unchanged on failure.
  GroupHandle addGroup(const GroupDef& def);
  /// Removes a group and its constraints. Throws chimera::Error on a stale or unknown handle.
  /// O(1): the handle turns stale at once and the group leaves every query, while its storage
  /// is dropped by compact(), which the next step() calls (one pass for all removals since).
  /// Warning: spans previously returned by positions()/velocities() are invalidated.
  void removeGroup(GroupHandle g);
  /// Drops the storage of the groups removed since the last step in one in-place pass over the
  /// arrays after the first of them (no allocation); step() calls it, and nothing changes if
  /// there is nothing to drop. The layout is the one removing each group at once would give.
  void compact();
  /// True when `g` names a live group.
  bool contains(GroupHandle g) const;
  /// Live groups in creation order.
  std::vector<GroupHandle> groups() const;

  /// Adds a static collider. Throws chimera::Error on non-finite or non-positive dimensions.
  ColliderHandle addCollider(const Collider& c);
  /// Removes a collider; throws chimera::Error on a stale or unknown handle.
  void removeCollider(ColliderHandle c);
  /// Moves a collider (kinematic); throws on a stale handle or non-finite pose.
  void setColliderPose(ColliderHandle c, const Pose& pose);

  // ---- rigid proxies (two-way coupling with bodies simulated elsewhere) ----

  /// Adds a rigid proxy. Throws chimera::Error on invalid shapes, mass or inertia.
  ProxyHandle addRigidProxy(const RigidProxyDef& def);
  /// Removes a proxy; throws on a stale handle.
  void removeRigidProxy(ProxyHandle p);
  /// Replaces the list of owner pairs (GroupDef::owner, RigidProxyDef::owner) that do not
  /// collide: a group and a group or proxy whose owners form a listed pair (either order) get
  /// no contacts. Throws chimera::Error on a pair naming ~0u or one owner twice.
  void setIgnoredPairs(std::span<const std::array<std::uint32_t, 2>> pairs);
  /// Refreshes a proxy's state from its real body (before a step); throws on a stale handle or
  /// non-finite values.
  void setRigidProxyState(ProxyHandle p, const Pose& pose, const Vec3& linearVelocity,
                          const Vec3& angularVelocity);
  /// Attaches particle `particle` of group `g` to the point `localPoint` (body frame) of proxy
  /// `p`: C = |x - (c + R localPoint)| = 0, with `compliance` (m/N), acting both ways (the
  /// proxy feels the pull). Removed with the group or the proxy (it has no handle of its own).
  /// Throws on stale handles or bad values.
  void attachToProxy(GroupHandle g, std::uint32_t particle, ProxyHandle p, const Vec3& localPoint,
                     float compliance = 0.0f);
  /// Scales the proxy's mass and inertia as the particles see them (>= 1; 1 by default), for
  /// a body its own world holds up (resting on the ground): inside the particle step it has no
  /// support, and a heavy cluster would push a light body away instead of resting on it
  /// (shock propagation, as in FleX, Macklin et al. 2014). Impulses stay equal and opposite,
  /// so momentum exchanged with the particles is still reported exactly.
  void setRigidProxyMassScale(ProxyHandle p, float scale);
  /// Impulses the particles exerted on the proxy during the last step.
  ProxyImpulse rigidProxyImpulse(ProxyHandle p) const;
  /// The proxy's pose and velocities at the end of the last step (advanced with its
  /// velocities and changed by the particles' impulses).
  Pose rigidProxyPose(ProxyHandle p) const;
  Vec3 rigidProxyLinearVelocity(ProxyHandle p) const;
  Vec3 rigidProxyAngularVelocity(ProxyHandle p) const;

  // ---- body joints (src/README.md, "Body joints") ----

  /// Adds a joint between two ends (groups, proxies, or one of them and the world). Throws
  /// chimera::Error on a stale handle, both ends the same or both the world, a frame that is
  /// not finite and unit, a restShape of the wrong size or not finite, lower > upper or
  /// limits outside [-pi, pi], a negative or non-finite compliance; the world is unchanged.
  /// Removed with either end's group or proxy.
  BodyJointHandle addBodyJoint(const BodyJointDef& def);
  /// Removes a joint; throws on a stale or unknown handle.
  void removeBodyJoint(BodyJointHandle j);
  /// True when `j` names a live joint.
  bool contains(BodyJointHandle j) const;
  /// The joint's residual at the current positions. Throws on a stale handle.
  BodyJointResidual bodyJointResidual(BodyJointHandle j) const;

  // ---- stepping ----

  /// Advances the world by dt seconds (finite, >= 1e-6; else throws chimera::Error before any
  /// change). Never throws otherwise; see StepReport for quarantined groups and broken links.
  const StepReport& step(float dt);

  // ---- per-group state ----

  std::uint32_t particleCount(GroupHandle g) const;
  /// Total live particles.
  std::uint32_t particleCount() const;
  /// Heap bytes held by the world's arrays (MemoryUsage); divided by particleCount() it is the
  /// bytes per particle of tests/bench. O(arrays), allocates nothing.
  MemoryUsage memoryUsage() const;
  /// Current positions of the group's particles (m). Invalidated by addGroup/removeGroup.
  std::span<const Vec3> positions(GroupHandle g) const;
  std::span<const Vec3> velocities(GroupHandle g) const;
  /// Particle masses (kg) as defined (pinned particles keep their mass).
  std::span<const float> masses(GroupHandle g) const;
  std::span<const float> inverseMasses(GroupHandle g) const;
  std::span<const float> radii(GroupHandle g) const;
  /// Sets all positions / velocities of a group (sizes must match, values finite; else throws,
  /// unchanged). Lifts a quarantine.
  void setPositions(GroupHandle g, std::span<const Vec3> x);
  void setVelocities(GroupHandle g, std::span<const Vec3> v);
  /// Adds an impulse (N s) to one particle of the group (no effect on pinned particles).
  void applyImpulse(GroupHandle g, std::uint32_t particle, const Vec3& impulse);
  /// Moves the kinematic target of an attachment (index within the group's definition).
  void setAttachmentTarget(GroupHandle g, std::uint32_t attachment, const Vec3& target);
  /// Contacts (with colliders, proxies or other groups) the group's particles had in the last
  /// sub-step of the last step: 0 means it was in free flight.
  std::uint32_t contactCount(GroupHandle g) const;
  /// True while the group is quarantined after a non-finite step.
  bool isQuarantined(GroupHandle g) const;

  /// The group's carried state (GroupCarry). Throws chimera::Error on a stale handle.
  GroupCarry groupCarry(GroupHandle g) const;
  /// Restores a carried state, after setPositions / setVelocities (which clear it). Throws
  /// chimera::Error, the group unchanged, on a stale handle, sizes other than the group's
  /// constraint and cluster counts, or non-finite or non-unit (within 1e-3) values.
  void setGroupCarry(GroupHandle g, const GroupCarry& c);

  // ---- per-group queries ----

  /// Sum of particle masses, kg (pinned included).
  float mass(GroupHandle g) const;
  /// Mass-weighted centroid, m.
  Vec3 centerOfMass(GroupHandle g) const;
  /// sum m_i v_i over movable particles, kg m/s.
  Vec3 linearMomentum(GroupHandle g) const;
  /// sum m_i (x_i - about) x v_i over movable particles, kg m^2/s.
  Vec3 angularMomentum(GroupHandle g, const Vec3& about) const;
  /// Angular momentum about the group's centre of mass.
  Vec3 angularMomentum(GroupHandle g) const;
  /// sum 1/2 m_i |v_i|^2 over movable particles, J.
  /// Elastic energy of the group's compliant distance links, sum of 1/2 C^2 / alpha over the
  /// links with compliance alpha > 0 that are not broken (hard links store none), J.
  double elasticEnergy(GroupHandle g) const;
  float kineticEnergy(GroupHandle g) const;
  /// Bounds of the particle spheres (positions inflated by radii).
  Aabb bounds(GroupHandle g) const;

  // ---- constraint state ----

  /// Force estimate |lambda| / h^2 of a distance constraint in the last sub-step, N.
  float distanceForce(GroupHandle g, std::uint32_t constraint) const;
  /// True when the distance constraint has broken.
  bool isBroken(GroupHandle g, std::uint32_t constraint) const;
  /// Rotation of a shape-matching cluster (warm-started each sub-step), world frame.
  Quat shapeMatchRotation(GroupHandle g, std::uint32_t cluster) const;
  /// Residual sum m_i |x_i - g_i|^2 of a shape-matching cluster at the current positions
  /// (kg m^2), recomputing the best fit rotation.
  float shapeMatchResidual(GroupHandle g, std::uint32_t cluster) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chimera::pbd
