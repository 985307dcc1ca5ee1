#pragma once
/// Bodies of a HybridWorld: their ids, their definitions and the policies that switch them
/// between representations.

#include <chimera/bridge/cluster_template.h>
#include <chimera/bridge/shape_desc.h>
#include <chimera/pbd/handle.h>
#include <chimera/pbd/types.h>

#include <cstdint>
#include <limits>
#include <memory>

namespace chimera {

using Vec3 = pbd::Vec3;
using Quat = pbd::Quat;
using Pose = pbd::Pose;
using Aabb = pbd::Aabb;
/// 32 layer bits and 32 mask bits; two things collide iff (a.layer & b.mask) != 0 and
/// (b.layer & a.mask) != 0 (pbd/types.h). Bodies, static geometry and ropes carry one, in both
/// representations (hybrid/README.md, "Collision filtering").
using CollisionFilter = pbd::CollisionFilter;

/// Identity of a body for its whole life: an index plus a generation (Box2D's b2BodyId). It
/// stays valid across switches of representation and is detected as stale once the body is
/// destroyed. A default-constructed id is invalid.
using BodyId = Handle<struct BodyTag>;

/// Identity of a piece of static geometry (same scheme: stale once removed).
using StaticId = Handle<struct StaticTag>;

/// Identity of a rope (HybridWorld::createRope; stale once destroyed).
using RopeId = Handle<struct RopeTag>;

/// How a body is simulated right now.
enum class Representation : std::uint8_t {
  Rigid,     ///< A btRigidBody in the Bullet world.
  Particles  ///< A particle group (cluster) in the particle world.
};

/// How a body moves.
enum class Motion : std::uint8_t {
  Dynamic,  ///< Moved by forces and contacts.
  /// Moved only by HybridWorld::setKinematicTarget (velocity from the motion over the step);
  /// pushes rigid and particle bodies as if of infinite mass and is never pushed; always Rigid
  /// (it cannot switch; the policies skip it).
  Kinematic
};

/// Surface material, used by both representations. A pair of surfaces combines by Bullet's
/// rules on both sides: friction is the product of the two coefficients (clamped to 10),
/// restitution the product e_a e_b, so the same pair bounces and slides alike whichever
/// representation each body is in (tested: rebound heights and sliding distances within 5 %).
/// Particles get it as a pbd::Material (hybrid/README.md, "Materials").
struct Material {
  float friction = 0.5f;     ///< Coulomb coefficient, finite, >= 0.
  float restitution = 0.0f;  ///< In [0, 1].
};

/// Impact policy: a Bullet contact whose applied impulse exceeds `threshold` turns the rigid
/// body into particles at the next step boundary.
struct ImpactPolicy {
  bool enabled = false;
  float threshold = 10.0f;  ///< N s, finite, > 0 (btManifoldPoint::getAppliedImpulse).
};

/// Rest policy: a particle body that has moved rigidly and slowly for `frames` consecutive
/// steps turns rigid. Measured each step: the RMS distance of the particles from their rigid
/// fit (`residual`, m), the RMS speed of the particles relative to the rigid velocity field
/// V + omega x r (`strainRate`, m/s), and the largest particle speed (`speed`, m/s). Hysteresis
/// (Mercier-Aubin et al. 2022): below all thresholds the counter grows; above twice any of them
/// it resets; in between it holds. A body that just turned into particles stays so for at least
/// `frames` steps.
struct RestPolicy {
  bool enabled = false;
  float residual = 2e-3f;    ///< m, > 0.
  float strainRate = 2e-2f;  ///< m/s, > 0.
  float speed = 5e-2f;       ///< m/s, > 0 (infinity: rigid motion at any speed counts as rest).
  int frames = 10;           ///< >= 1.
};

/// Fracture policy: when links of a particle body break (ClusterSettings::breakable), the
/// connected components of the unbroken links become new rigid bodies with new ids, and the
/// parent is destroyed (a FractureEvent names both).
struct FracturePolicy {
  bool enabled = false;
  /// Fragments with fewer particles than this are still created (momentum stays exact), but as
  /// rigid spheres / hulls with no template of their own: they can never become particles.
  std::uint32_t minParticlesForTemplate = 4;
};

/// Which policies act on a body. They compose: e.g. impact + rest is "particles while it is
/// being hit, rigid once it settles".
struct Policies {
  ImpactPolicy impact;
  RestPolicy rest;
  FracturePolicy fracture;
  bool regionOfInterest = false;  ///< Inside a world region: particles; outside: rigid.
  bool budget = true;             ///< Counts against (and may be rigidified by) the budget.
};

/// Everything that makes a body; validated by HybridWorld::createBody.
struct BodyDef {
  /// Shape in the body frame (origin at the centre of mass, as Bullet requires).
  bridge::ShapeDesc shape = bridge::ShapeDesc::box(Vec3::Constant(0.5f));
  float mass = 1.0f;  ///< kg, finite, > 0 (static geometry has its own calls).
  Material material;
  Pose pose;                            ///< Centre of mass and orientation (unit quaternion).
  Vec3 linearVelocity = Vec3::Zero();   ///< m/s, Bullet's convention (hybrid/README.md).
  Vec3 angularVelocity = Vec3::Zero();  ///< rad/s, world frame.
  /// How the body is sampled into particles. The material of the particle group is taken from
  /// `material` (settings.material is ignored).
  bridge::ClusterSettings cluster;
  /// A template to use instead of sampling (shared between bodies); null: HybridWorld samples
  /// the shape once per distinct (shape, mass, settings) and shares the result. Its mass
  /// properties must equal the body's Bullet mass and inertia.
  std::shared_ptr<const bridge::ClusterTemplate> clusterTemplate;
  Representation representation = Representation::Rigid;
  Policies policies;
  /// Continuous collision detection always (HybridSettings::ccdMotion): the body is swept with
  /// its shape whenever it moves more than ccdMotion in a step, not only when it is fast for
  /// its size (HybridSettings::autoCcd). Fracture fragments get it automatically.
  bool ccd = false;
  /// Which bodies, ropes and static geometry it collides with, whichever representation it or
  /// they are in; kept across switches and by its fragments. Any bits are valid.
  CollisionFilter filter;
  /// Dynamic or Kinematic (then `representation` must be Rigid; `mass` is its nominal mass,
  /// what mass() and the momentum queries report).
  Motion motion = Motion::Dynamic;
  /// A sensor: its overlaps with bodies, ropes' bodies and static geometry are reported as
  /// contact events (ContactEvent::sensor) and make no contact response on either side, in
  /// both representations (Bullet: CF_NO_CONTACT_RESPONSE; particles: a sensor group or proxy).
  /// It still falls under gravity unless it is kinematic.
  bool sensor = false;
};

}  // namespace chimera
