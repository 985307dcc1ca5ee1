#pragma once
/// Limits that single-precision physics can honour: world extent, sizes, masses, speeds,
/// gravity, time step, sub-steps, steps per run and counts. Each constant says why it has its
/// value; each validate* function throws chimera::Error "field: reason (limit)" for the first
/// value outside them and changes nothing. HybridWorld's creation calls and the scene loader
/// (demos/scenes) apply them; they are public so a caller can check input before building a
/// world. The limits are listed with their reasons in demos/README.md ("Limits").

#include <chimera/hybrid/hybrid_world.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace chimera::limits {

/// m, largest |coordinate| of any position (bodies, static geometry, ropes, regions). A float
/// has 24 significant bits: at 1e4 m its spacing is ~1 mm (0.98 mm), the smallest body size
/// (kMinSize), so positions farther out cannot resolve the smallest bodies or contact slops.
inline constexpr float kMaxCoordinate = 1.0e4f;
/// m, smallest radius, half extent or particle radius of a body (a capsule's half height may
/// be 0). Bullet's default collision margin is 4 cm and its contact breaking threshold 2 cm;
/// below 1 mm contacts are lost to float rounding of positions of order 1 m (1e-7 m).
inline constexpr float kMinSize = 1.0e-3f;
/// m, largest radius, half extent or hull/mesh vertex distance of a dynamic body. Bullet's
/// contact thresholds are absolute (cm scale), so a body 1e6 times its own contact margin has
/// contact normals dominated by rounding of its corner positions (1e3 * 2^-24 = 6e-5 m).
inline constexpr float kMaxSize = 1.0e3f;
/// m, largest half extent of static geometry: a static ground box may span the whole world.
inline constexpr float kMaxStaticSize = kMaxCoordinate;
/// kg, lightest body. Its smallest inertia (kMinMass kMinSize^2 = 1e-9 kg m^2) and inverse mass
/// and inertia (1e3, 1e9) stay normal floats whose products with float impulses do not
/// overflow; lighter bodies also fall below the rounding of impulse sums against kMaxMass.
inline constexpr float kMinMass = 1.0e-3f;
/// kg, heaviest body: a mass ratio of 1e9 to the lightest is the most the float impulse sums
/// of one contact island can carry (2^-24 ~ 6e-8 relative: smaller impulses vanish anyway);
/// momenta (kMaxMass kMaxSpeed = 1e9) and energies (1e12 J) stay far from float overflow.
inline constexpr float kMaxMass = 1.0e6f;
/// m/s, largest linear speed of a body or rope particle. At 60 Hz a body moves 17 m per step,
/// at kMaxDt 100 m: Bullet has no continuous collision detection here, so faster bodies pass
/// through everything; and kMaxSpeed kMaxDt stays far below kMaxCoordinate.
inline constexpr float kMaxSpeed = 1.0e3f;
/// rad/s, largest angular speed (160 turns/s). Bullet clamps |omega| dt to pi/2 per step
/// anyway (94 rad/s at 60 Hz); the limit keeps omega x r (<= kMaxAngularSpeed kMaxSize) and
/// the particles' velocities of a spinning cluster finite and within float precision.
inline constexpr float kMaxAngularSpeed = 1.0e3f;
/// m/s^2, largest |gravity| (~100 g). The resting-contact thresholds (2 |g| dt) and the
/// free-flight velocity shift (g dt / 2) scale with it; at kMaxDt it moves a body 10 m per
/// step, more than any body size below kMaxSize can catch in its contacts.
inline constexpr float kMaxGravity = 1.0e3f;
/// s, shortest fixed step. Below it a second of simulation needs more than 1e4 steps and
/// position updates v dt of slow bodies (1 mm/s: 1e-7 m) fall below the float spacing of
/// positions at 1 m.
inline constexpr float kMinDt = 1.0e-4f;
/// s, longest fixed step (10 Hz): contact and shape-matching stability need dt well below a
/// body's free-fall time over its size; the bundled scenes run at 1/60 s.
inline constexpr float kMaxDt = 0.1f;
/// Most particle sub-steps per step. At kMinDt the sub-step h = 1e-6 s already makes g h^2
/// (1e-11 m) vanish against float positions; more sub-steps only cost time.
inline constexpr int kMaxSubsteps = 100;
/// Most Bullet solver iterations per step: sequential impulses converge in tens; 1000 is a
/// generous ceiling that keeps a step's cost bounded.
inline constexpr int kMaxSolverIterations = 1000;
/// Most steps of one run (a scene's seconds / dt): one hour at 60 Hz. Keeps a comparison run
/// finite whatever the scene asks (a 1e-9 s step would otherwise run practically forever).
inline constexpr std::uint64_t kMaxStepsPerRun = 216000;
/// s, longest run a scene may declare (one hour).
inline constexpr float kMaxRunSeconds = 3600.0f;
/// Most bodies in a world (a scene with its grids expanded): each costs a btRigidBody, a shape
/// and a table entry (~2 kB), and the loader builds every scene three times to check it.
inline constexpr std::size_t kMaxBodies = 10000;
/// Most live particles in a world (bodies in Particles and ropes): ~150 B each with the
/// spatial hash and constraints, 150 MB; also the cap of one cluster's sampling.
inline constexpr std::size_t kMaxParticles = 1000000;
/// Largest friction coefficient: Bullet clamps the combined (product) friction to 10.
inline constexpr float kMaxFriction = 10.0f;

}  // namespace chimera::limits

namespace chimera {

/// A position within the world extent (|each coordinate| <= kMaxCoordinate); `field` names it.
void validatePositionLimits(const Vec3& x, const std::string& field);
/// Linear speed <= kMaxSpeed and angular speed <= kMaxAngularSpeed; `field` prefixes the names.
void validateVelocityLimits(const Vec3& linear, const Vec3& angular, const std::string& field);
/// A shape's dimensions in [kMinSize, kMaxSize] (capsule half height in [0, kMaxSize]), hull,
/// mesh and compound child points within kMaxSize of the body origin.
void validateShapeLimits(const bridge::ShapeDesc& s, const std::string& field);
/// Everything of a body definition the limits bound: shape, mass, friction, pose, velocities,
/// cluster particle radius and particle cap. Throws chimera::Error "field: reason (limit)".
void validateBodyDefLimits(const BodyDef& def);
/// World settings: gravity, fixedDt, substeps, solver iterations, contact slop.
void validateSettingsLimits(const HybridSettings& s);
/// A rope: particle count, positions, mass, radius, friction, pin offsets.
void validateRopeDefLimits(const RopeDef& def);
/// A static plane: finite unit-able normal and |offset| <= kMaxCoordinate.
void validateStaticPlaneLimits(const Vec3& normal, float offset);
/// A static box: half extents in [kMinSize, kMaxStaticSize], centre within the world.
void validateStaticBoxLimits(const Vec3& half, const Pose& pose);
/// A run of `seconds` at fixed step `dt`: seconds in (0, kMaxRunSeconds], dt in
/// [kMinDt, kMaxDt], ceil(seconds / dt) <= kMaxStepsPerRun.
void validateRunLimits(double seconds, float dt);
/// Counts of a world: bodies <= kMaxBodies, particles <= kMaxParticles.
void validateCountLimits(std::size_t bodies, std::size_t particles);

}  // namespace chimera
