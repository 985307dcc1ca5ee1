#pragma once
/// HybridWorld: one world in which each body is a Bullet rigid body or an XPBD particle cluster,
/// the two kinds touching each other both ways, and bodies changing representation at step
/// boundaries while keeping their id. One step() runs seven timed stages (commands, rigid step,
/// gather, particle step, write back, policies, report). Velocities follow each
/// representation's convention: Bullet's stored velocity lags the true one by g dt / 2 in free
/// flight, and a switch in free flight converts between the two. The design (stages, coupling,
/// velocity convention, policies, switching, ids) is in hybrid/README.md.
/// Not thread-safe; no hidden threads; deterministic: the same calls give bit-identical results.
/// Errors: a call that rejects its input throws chimera::Error naming the field and value and
/// leaves the world unchanged; step() never throws.

#include <chimera/bridge/conversion.h>
#include <chimera/hybrid/body.h>
#include <chimera/hybrid/debug_draw.h>
#include <chimera/hybrid/events.h>
#include <chimera/hybrid/joints.h>
#include <chimera/hybrid/spatial_queries.h>
#include <chimera/pbd/error.h>
#include <chimera/pbd/particle_world.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

class btRigidBody;
class btDiscreteDynamicsWorld;

namespace chimera {

/// World configuration; validated by the HybridWorld constructor.
struct HybridSettings {
  Vec3 gravity = Vec3(0.0f, -9.81f, 0.0f);  ///< m/s^2, both sides.
  float fixedDt = 1.0f / 60.0f;             ///< s, > 0: the step step() takes.
  int substeps = 10;                        ///< Particle sub-steps per step, >= 1.
  int solverIterations = 10;                ///< Bullet sequential impulse iterations, >= 1.
  /// Particle world settings. Its gravity and substeps are `gravity` and `substeps` above:
  /// leave them at pbd::WorldSettings' defaults or set them equal; any other value is refused
  /// (chimera::Error naming HybridSettings.particles.gravity or .substeps).
  pbd::WorldSettings particles;
  /// Cap on live particles (Policies::budget bodies): when exceeded after a step, the particle
  /// bodies with the lowest kinetic energy (ties: lowest index) turn rigid until it is met, and
  /// switches to particles that would exceed it are refused (the body stays rigid).
  std::uint32_t particleBudget = std::numeric_limits<std::uint32_t>::max();
  /// m: contact distance below which a body counts as touching (free-flight test of a switch).
  float contactSlop = 0.01f;
  /// Bullet's multi-point plane contacts (btDefaultCollisionConfiguration::
  /// setPlaneConvexMultipointIterations(3, 3)): a box that enters the world resting on a plane
  /// gets its four corner contacts in its first step instead of one, so it does not tip (a body
  /// switched to rigid on the ground would otherwise rock at ~0.1 m/s). A plain Bullet world to
  /// compare with must make the same call.
  bool planeMultipointContacts = true;
  /// Bullet's split impulse for every penetrating contact (btContactSolverInfo::m_splitImpulse
  /// on, m_splitImpulsePenetrationThreshold 0): overlap is removed by a separate position
  /// correction, not by a velocity bias. Bullet's default uses the bias for overlaps shallower
  /// than 4 cm, and the bias adds energy at every impact: a box dropped 1 m with restitution
  /// 0.3 / 0.6 / 0.9 rebounded 39 / 25 / 17 % above e^2 h; with the split 0.83 / 0.97 / 0.99 of
  /// it (hybrid/README.md, "Materials"). A plain Bullet world to compare with must set the same.
  bool rigidSplitImpulse = true;
  /// Shock propagation for bodies Bullet holds up (a contact from below with static geometry
  /// or with a body held up, through stacks): while particle groups rest on such a body from
  /// above, the particles see its mass and inertia scaled by max(1, supportMassRatio * (mass
  /// of those groups) / (its mass)), so a heavy cluster rests on a light box instead of pushing
  /// it into the ground within the particle step. Impulses stay equal and opposite and reach
  /// Bullet exactly. Free bodies, and bodies touched from the side or below, keep scale 1.
  float supportMassRatio = 100.0f;
  /// Measure the energy ledger (HybridStepReport::energy) each step: O(bodies + particles)
  /// per stage that changes state; off, the ledger stays zero.
  bool energyLedger = true;
  /// Continuous collision detection (hybrid/README.md, "Continuous collision detection"): a
  /// rigid body with BodyDef::ccd, and every fracture fragment, that moves more than
  /// min(ccdMotion, half its smallest extent) in a step is swept with its shape and stopped at
  /// the first time of impact (velocity kept; the next step's contact gives its restitution).
  /// m, > 0.
  float ccdMotion = 0.005f;
  /// The same for every rigid body that moves more than half its smallest extent in a step (a
  /// small fast body, which would otherwise sink that deep or pass through thin geometry).
  /// Also: impacts of a body with a static plane it bounces on (combined restitution > 0) are
  /// met at their time of impact within the step, so its rebound does not depend on where in
  /// the step it arrives (hybrid/README.md, "Continuous collision detection").
  /// Off: only ccd bodies and fragments are swept, and bounces are Bullet's own.
  bool autoCcd = true;
  /// Report contact events (HybridStepReport::contacts): Bullet's manifolds and the particle
  /// world's contact summaries (pbd::WorldSettings::contactSummaries is set from this), merged
  /// per pair each step. O(manifolds + particle contacts).
  bool contactEvents = true;
  /// Budget of work per step (hybrid/README.md, "Budgets"): at most this many fractures and
  /// this many switches are applied in a step's stage 1; the rest stay queued, in the order
  /// they were queued (within one step: ascending body index), and go first in later steps.
  /// 0: unlimited (every queued fracture and switch is applied at once).
  std::uint32_t maxFracturesPerStep = 0;
  std::uint32_t maxSwitchesPerStep = 0;  ///< See maxFracturesPerStep.
};

/// A rope (chain of particles joined by distance constraints), optionally pinned two-way to
/// rigid bodies at its ends.
struct RopeDef {
  std::vector<Vec3> points;  ///< Particle positions, m (>= 2; consecutive ones are linked).
  float mass = 0.1f;         ///< kg per particle, > 0.
  float radius = 0.02f;      ///< m, > 0.
  float compliance = 0.0f;   ///< m/N, >= 0, of the links.
  Material material;
  /// Body the first / last particle hangs from (unset: free end), at a point in its body frame.
  BodyId startBody, endBody;
  Vec3 startLocal = Vec3::Zero(), endLocal = Vec3::Zero();
  /// Which bodies and static geometry the rope's particles collide with (its pins hold
  /// regardless).
  CollisionFilter filter;
};

/// The hybrid world (hybrid/README.md).
class HybridWorld {
 public:
  /// Throws chimera::Error on invalid settings.
  explicit HybridWorld(const HybridSettings& settings = {});
  ~HybridWorld();
  HybridWorld(HybridWorld&&) noexcept;
  HybridWorld& operator=(HybridWorld&&) noexcept;
  HybridWorld(const HybridWorld&) = delete;
  HybridWorld& operator=(const HybridWorld&) = delete;

  const HybridSettings& settings() const;

  // ---- static geometry (created once, collides with both representations) ----

  /// The half-space below `normal . x = offset` (normal normalised). Bullet: btStaticPlaneShape;
  /// particles: a plane collider.
  /// `filter`: which bodies and ropes it collides with (every static takes one). `sensor`: its
  /// overlaps are reported as contact events and make no contact response (every static).
  StaticId addStaticPlane(const Vec3& normal, float offset, const Material& m = {},
                          const CollisionFilter& filter = {}, bool sensor = false);
  /// A static box of half extents `half` (outer size, m) placed at `pose`.
  StaticId addStaticBox(const Vec3& half, const Pose& pose, const Material& m = {},
                        const CollisionFilter& filter = {}, bool sensor = false);
  /// A static triangle mesh (Bullet: btBvhTriangleMeshShape; particles: the particle world's
  /// BVH mesh collider). Need not be closed; triangles face counter-clockwise side out.
  StaticId addStaticMesh(std::span<const Vec3> vertices,
                         std::span<const std::array<std::uint32_t, 3>> triangles,
                         const Material& m = {}, const CollisionFilter& filter = {},
                         bool sensor = false);
  /// Removes a piece of static geometry (its Bullet body and its particle collider). Throws
  /// chimera::Error on a stale or unknown id, world unchanged.
  void removeStatic(StaticId id);

  // ---- bodies ----

  /// Creates a body, immediately (calls outside step() are at a step boundary). Validates the
  /// definition (shape, mass, material, pose, velocities, cluster settings: the cluster template
  /// is built or taken from the cache now, so a body that cannot be sampled is refused) and
  /// throws chimera::Error naming the field, world unchanged.
  BodyId createBody(const BodyDef& def);
  /// Destroys a body (and cancels its queued switch). Throws on a stale or unknown id. Ropes
  /// pinned to it lose that pin.
  void destroyBody(BodyId id);
  /// Stops (ignore = true) or restores (false) contacts between two bodies, whichever
  /// representation each is in, on top of their CollisionFilters; kept across switches and
  /// dropped when either body is destroyed. Takes effect now (Bullet's pairs of the two are
  /// rebuilt). Throws chimera::Error on a stale or unknown id or a == b, world unchanged.
  void ignoreCollision(BodyId a, BodyId b, bool ignore = true);
  /// True when contacts between `a` and `b` are ignored. Throws on a stale or unknown id.
  bool collisionIgnored(BodyId a, BodyId b) const;
  /// True when `id` names a live body.
  bool contains(BodyId id) const;
  /// Live bodies in index order.
  std::vector<BodyId> bodies() const;
  std::size_t bodyCount() const;

  /// Queues a change of representation, applied at the start of the next step (stage 1) in
  /// ascending body index; the last request for a body wins. A request for the current
  /// representation cancels a queued one. Throws on a stale or unknown id, for a kinematic
  /// body, and for Representation::Particles on a body a rope is pinned to.
  void requestSwitch(BodyId id, Representation to);
  /// Moves a kinematic body to `pose` over the next step: Bullet gives it the velocity
  /// (pose - current) / dt for that step's contacts, the particle world sweeps its proxy along
  /// the same path, and it ends the step exactly at `pose`. Without a new target it stays put
  /// (velocity zero). Throws chimera::Error on a stale id, a body that is not kinematic, or a
  /// pose that is not finite and unit, world unchanged.
  void setKinematicTarget(BodyId id, const Pose& pose);
  /// Replaces the region-of-interest regions (bodies with Policies::regionOfInterest whose
  /// centre of mass lies in any of them become particles, the others rigid). Throws on
  /// non-finite or empty regions.
  void setRegionsOfInterest(std::span<const Aabb> boxes, std::span<const Vec3> sphereCentres = {},
                            std::span<const float> sphereRadii = {});

  // ---- ropes ----

  /// Creates a rope of particles; pins to rigid bodies act both ways (the body feels the pull).
  /// Throws on bad values, unknown bodies, or bodies that are not rigid.
  RopeId createRope(const RopeDef& def);
  /// Particle positions of a rope, m. Invalidated by any structural change.
  std::span<const Vec3> ropePositions(RopeId id) const;
  /// Destroys a rope: its particle group and its pins (the bodies it hung from are free to
  /// switch again). Throws chimera::Error on a stale or unknown id, world unchanged.
  void destroyRope(RopeId id);

  // ---- joints (hybrid/README.md, "Joints") ----

  /// Joins body A to body B (or to the world) at anchors in their body frames. Both bodies
  /// rigid: a Bullet constraint (btPoint2PointConstraint, btHingeConstraint,
  /// btFixedConstraint); either in Particles: a particle-world joint on the cluster's fitted
  /// frame, the rigid end through its proxy. Switches convert it at the step boundary. Throws
  /// chimera::Error on an unset, stale or unknown body, bodyA == bodyB, non-finite anchors, a
  /// zero or non-finite axis, lower > upper or limits outside [-pi, pi]; world unchanged.
  JointId addJoint(const JointDef& def);
  /// Removes a joint. Throws chimera::Error on a stale or unknown id, world unchanged.
  void removeJoint(JointId id);
  /// True when `id` names a live joint. destroyBody removes the joints of the body (and a
  /// fracture those of its parent): their ids turn stale.
  bool contains(JointId id) const;
  /// Live joints in index order.
  std::vector<JointId> joints() const;
  /// The joint's anchors, axes and hinge angle now. Throws on a stale or unknown id.
  JointState jointState(JointId id) const;

  // ---- stepping ----

  /// Advances by settings().fixedDt through the seven stages. Never throws.
  const HybridStepReport& step();
  /// The last step's report.
  const HybridStepReport& lastReport() const;
  /// Steps taken so far.
  std::uint64_t stepCount() const;
  /// A counter that advances with every structural change: createBody, destroyBody, createRope
  /// (also one refused after its particles were added), destroyRope, and each switch and
  /// fracture applied in a step's stage 1. While it is unchanged, spans returned by
  /// particlePositions() and ropePositions() stay valid (the Python bindings check it before
  /// every access to a particle view). Static geometry and failed calls that changed nothing
  /// leave it as it is.
  std::uint64_t structureVersion() const;

  // ---- queries (both representations; throw on a stale or unknown id) ----

  Representation representation(BodyId id) const;
  /// True when a switch is queued for the body.
  bool switchPending(BodyId id) const;
  /// What a renderer draws: centre of mass and orientation of the body frame (for particles the
  /// warm-started shape-matching fit of the last step, or the conversion's pose).
  Pose transform(BodyId id) const;
  /// Centre of mass, m.
  Vec3 centerOfMass(BodyId id) const;
  /// m/s, in the representation's convention (Rigid: Bullet's stored velocity, which in free
  /// flight lags the true velocity by g dt / 2; hybrid/README.md).
  Vec3 linearVelocity(BodyId id) const;
  /// rad/s, world frame (Particles: I^-1 L with the template inertia in the fitted frame).
  Vec3 angularVelocity(BodyId id) const;
  /// kg.
  float mass(BodyId id) const;
  /// kg m/s.
  Vec3 linearMomentum(BodyId id) const;
  /// kg m^2/s about the centre of mass, world frame.
  Vec3 angularMomentum(BodyId id) const;
  /// J (Particles: including vibration and deformation).
  float kineticEnergy(BodyId id) const;
  /// World bounds (Rigid: Bullet's shape AABB, margins included; Particles: particle spheres).
  Aabb bounds(BodyId id) const;
  /// The body's cluster template (shared).
  std::shared_ptr<const bridge::ClusterTemplate> clusterTemplate(BodyId id) const;
  /// The particle group of a body in Particles (unset handle in Rigid).
  pbd::GroupHandle particleGroup(BodyId id) const;
  /// Particle positions of a body in Particles (empty in Rigid). Invalidated by any structural
  /// change (creation, destruction, switch).
  std::span<const Vec3> particlePositions(BodyId id) const;
  /// Particle groups of the live debris (ClusterSettings::smallFragments = Debris), oldest
  /// first; invalidated by the next step. Debris is no body: it collides with static geometry,
  /// particle bodies and rigid bodies (through their proxies), and is not seen by queries.
  std::span<const pbd::GroupHandle> debrisGroups() const;

  // ---- spatial queries (both representations; hybrid/README.md, "Spatial queries") ----

  /// The closest hit of the segment from `origin` to `origin + translation`, or nothing.
  /// Rigid bodies and static geometry through Bullet's rayTest, particle bodies through their
  /// particle spheres (only groups whose bounds the segment crosses are scanned). A shape that
  /// contains `origin` is not hit from inside. Throws chimera::Error on non-finite input or a
  /// zero translation.
  std::optional<QueryHit> rayCast(const Vec3& origin, const Vec3& translation,
                                  const QueryFilter& filter = {}) const;
  /// Every hit of the segment, at most one per target (its first), sorted by fraction (ties:
  /// bodies by index, then static geometry by index). Throws like rayCast.
  std::vector<QueryHit> rayCastAll(const Vec3& origin, const Vec3& translation,
                                   const QueryFilter& filter = {}) const;
  /// The first hit of a sphere of `radius` swept from `centre` by `translation` (shapeCast
  /// with a sphere). Throws on non-finite input, a radius <= 0 or a zero translation.
  std::optional<QueryHit> sphereCast(const Vec3& centre, float radius, const Vec3& translation,
                                     const QueryFilter& filter = {}) const;
  /// The first hit of `shape` (Box, Sphere or Capsule, in its body frame) swept without
  /// rotation from `start` by `translation`: Bullet's convexSweepTest against rigid bodies and
  /// static geometry, Bullet's GJK convex cast against each candidate particle sphere. Targets
  /// the shape already overlaps at `start` are not reported (use overlap). Throws on another
  /// shape type, an invalid shape, a pose that is not finite and unit, or a zero translation.
  std::optional<QueryHit> shapeCast(const bridge::ShapeDesc& shape, const Pose& start,
                                    const Vec3& translation, const QueryFilter& filter = {}) const;
  /// Every target that `shape` (Box, Sphere or Capsule) placed at `pose` overlaps (Rigid and
  /// static: Bullet's contactTest, penetration > 0; Particles: any particle sphere
  /// intersecting the shape), each once, bodies by index then static geometry by index. The
  /// hits' point, normal and fraction are unset (QueryTarget only). Throws like shapeCast.
  std::vector<QueryTarget> overlap(const bridge::ShapeDesc& shape, const Pose& pose,
                                   const QueryFilter& filter = {}) const;
  /// overlap() with the axis-aligned box `box` (non-empty, finite).
  std::vector<QueryTarget> overlapAabb(const Aabb& box, const QueryFilter& filter = {}) const;

  // ---- actions (both representations) ----

  /// Adds an impulse (N s) at a world point, now. Rigid: btRigidBody::applyImpulse; Particles:
  /// the rigid-body response dv_i = J/M + (I^-1 (r x J)) x r_i spread over the particles.
  /// Throws on a stale id or non-finite values.
  void applyImpulse(BodyId id, const Vec3& impulse, const Vec3& worldPoint);
  /// Adds a force (N) at a world point, acting during the next step only (the torque about the
  /// centre of mass is kept). Particles receive it as the impulse F dt at the start of the
  /// particle step.
  void applyForce(BodyId id, const Vec3& force, const Vec3& worldPoint);
  /// Sets the velocities (Rigid: Bullet's convention), keeping the pose. Throws on non-finite.
  void setVelocity(BodyId id, const Vec3& linear, const Vec3& angular);

  /// Runs the particle world's parallel loops on a game's job system instead of its built-in
  /// pool (HybridSettings::particles.threads); nullptr goes back to the pool. Not owned: it must
  /// outlive its use. The results are the same bits (pbd::ParticleWorld::setJobSystem). Bullet's
  /// side stays single-threaded (hybrid/README.md, "Threads").
  void setJobSystem(pbd::JobSystem* jobs);

  // ---- snapshots (hybrid/README.md, "Snapshots") ----

  /// The whole world as bytes (save games, rollback): settings, static geometry, every body in
  /// its current representation (Bullet state, or the particle group's full solver state),
  /// ids with their generations and free lists, queued switches and fractures, policy
  /// counters, ropes, joints, kinematic targets, ignore lists, regions of interest, the step
  /// counter, Bullet's contact manifolds with their warm-starting impulses. A versioned,
  /// sectioned, little-endian format with a CRC-32 (hybrid/README.md, "Snapshots"). Rebuilt
  /// instead (float-rounding differences): Bullet's broadphase and joint constraints, the
  /// particle world's proxies and caches; lastReport() is empty until the next step.
  std::vector<std::uint8_t> saveSnapshot() const;
  /// Replaces the world by the one `bytes` describe (from saveSnapshot of any world). A fresh
  /// world is built from the bytes and swapped in only when everything parsed and validated;
  /// otherwise throws chimera::Error naming the section and field, this world unchanged. Ids
  /// (bodies, statics, ropes, joints) and the ids handed out afterwards equal the original's;
  /// two worlds restored from one snapshot evolve bit-identically. Spans into the particle
  /// storage and the last report are invalidated.
  void restoreSnapshot(std::span<const std::uint8_t> bytes);

  /// Hash of every live body's representation, pose and velocities and of every particle's
  /// position and velocity (FNV-1a over the bits): equal hashes mean bit-identical states.
  std::uint64_t stateHash() const;

  /// Draws the world through `draw` (hybrid/README.md, "Debug draw"): `flags` is a set of
  /// DebugDrawFlags (shapes of bodies in either representation and of static geometry, sensors
  /// in green; particle spheres; unbroken links; proxies in use; the last step's contacts as a
  /// point, a 0.1 m normal, an impulse line of 0.1 m per N s with its value as text; joints
  /// (none yet); body bounds; regions of interest). Changes nothing.
  void debugDraw(DebugDraw& draw, std::uint32_t flags = kDrawAll) const;

  /// The particle world (read-only).
  const pbd::ParticleWorld& particleWorld() const;

  /// Escape hatch: the Bullet body (also while the body is particles, when it is out of the
  /// Bullet world). Warning: changing it while the body is particles has no effect; pointers
  /// stay valid until the body is destroyed.
  btRigidBody* bulletBody(BodyId id);
  /// Escape hatch: the Bullet world. Adding or removing bodies through it is not supported.
  btDiscreteDynamicsWorld* bulletWorld();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chimera
