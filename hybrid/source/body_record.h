#pragma once
// detail::Body, one row of HybridWorld's body table, grouped by the part of the world it serves.

#include <chimera/bridge/bullet_translation.h>
#include <chimera/hybrid/body.h>
#include <chimera/hybrid/events.h>
#include <chimera/pbd/particle_world.h>

#include <btBulletDynamicsCommon.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace chimera::detail {

// The Bullet side, alive for the body's whole life (the btRigidBody is merely out of the world
// while the body is particles). Declaration order matters: `body` is destroyed before `shape`.
struct RigidPart {
  bridge::BulletShape shape;
  std::unique_ptr<btRigidBody> body;
  Vec3 localInertia = Vec3::Ones();  // Bullet's, body frame
  // The last finite pose seen at the end of a step (restored if Bullet's state turns
  // non-finite), and whether the body is quarantined (out of the Bullet world, frozen).
  Pose lastFinite;
  bool quarantined = false;
  std::uint64_t supportMark = 0;  // == Impl::supportStamp: Bullet holds it up this step
  std::uint64_t liftMark = 0;     // == Impl::liftStamp: lifted by this step's write-back
  float lift = 0.0f;              // m along up, valid with liftMark
  std::uint64_t stackMark = 0;    // == Impl::stackStamp: rests on (or is) a stack's root
};

// The particle side, meaningful while the body is Particles.
struct ParticlePart {
  pbd::GroupHandle group;
  Pose pose;  // last fitted pose (warm start of the next fit; the renderer's transform)
  // Contacts of the group in the last sub-step of the last step (free-flight test of a switch
  // to rigid); known once the group has been through a step.
  std::uint32_t lastContacts = 0;
  bool contactsKnown = false;
  // Bounds of the particle spheres, refreshed whenever the positions change (entering
  // Particles, and each step's fit in stage 6): the spatial queries' per-group culling volume.
  Aabb bounds;
  float maxRadius = 0.0f;  // largest particle radius (fixed for the group's life)
};

// The body's rigid proxy in the particle world: Rigid, near particles (or pinned by a rope).
struct ProxyLink {
  pbd::ProxyHandle handle;
  bool used = false;    // refreshed by this step's gather
  bool parked = false;  // kept for reuse, far away (no allocation when it is needed again)
  int idle = 0;         // steps without particles near it (active, then parked)
  float massScale = 1.0f;
  Vec3 loadCentre = Vec3::Zero();  // mass centre of the particle groups resting on it
  float impulse = 0.0f;            // |linear impulse| the particles gave it in the last step, N s
  // The load of particles resting on it (shock propagation), handed to Bullet at the start of
  // the next rigid step, where its support takes it (Impl::loaded lists the bodies).
  Vec3 deferredImpulse = Vec3::Zero(), deferredTorque = Vec3::Zero();
  // Mass of the rigid bodies resting on it in Bullet's world (it is not held up): the proxy
  // carries them within the particle step (massScale = 1 + stackMass / mass).
  float stackMass = 0.0f;
  int ropePins = 0;   // rope ends attached to it
  int jointPins = 0;  // particle-world joints attached to it (the proxy is kept while > 0)
  // The body's shape as particle-world colliders in the body frame (built on first use).
  std::vector<pbd::Collider> shapes;
  bool shapesBuilt = false;
};

// A switch (or fracture) queued for the next step's stage 1.
struct PendingSwitch {
  bool queued = false;
  Representation to = Representation::Rigid;
  SwitchCause cause = SwitchCause::Request;
  bool fracture = false;
};

// The policies' memory.
struct PolicyState {
  int restFrames = 0;
  std::uint64_t framesInRep = 0;
};

// A body: hot state first, the definition (cold) last.
struct Body {
  bool alive = false;
  Representation rep = Representation::Rigid;
  ProxyLink proxy;
  ParticlePart particle;
  PendingSwitch pending;
  PolicyState policy;
  // Force and torque (about the centre of mass) for the next step.
  Vec3 force = Vec3::Zero();
  Vec3 torque = Vec3::Zero();
  // Kinematic: the pose setKinematicTarget asked for, applied at the next rigid step.
  Pose kinematicTarget;
  bool targetPending = false;
  int joints = 0;  // live joints with this body at either end
  bool kinematic() const { return def.motion == Motion::Kinematic; }
  RigidPart rigid;
  std::shared_ptr<const bridge::ClusterTemplate> cluster;
  BodyDef def;
};

}  // namespace chimera::detail
