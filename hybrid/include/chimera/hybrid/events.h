#pragma once
/// What a HybridWorld step reports: switches, fractures, quarantines and per-stage timings.

#include <chimera/bridge/conversion.h>
#include <chimera/hybrid/body.h>

#include <cstdint>
#include <span>
#include <vector>

namespace chimera {

/// Why a body changed representation.
enum class SwitchCause : std::uint8_t {
  Request,           ///< HybridWorld::requestSwitch.
  Impact,            ///< ImpactPolicy.
  Rest,              ///< RestPolicy.
  RegionOfInterest,  ///< Policies::regionOfInterest.
  Budget             ///< HybridSettings::particleBudget exceeded.
};

/// A body changed representation at the start of the step that reports it.
struct SwitchEvent {
  BodyId body;
  Representation from = Representation::Rigid;
  Representation to = Representation::Particles;
  SwitchCause cause = SwitchCause::Request;
  /// True when the body was in free flight (no contact) and its velocity was shifted by
  /// g dt / 2 between Bullet's and the particles' convention (hybrid/README.md).
  bool freeFlight = false;
  /// The bridge's figures for the conversion (momenta, energies, fit).
  bridge::ConversionReport report;
};

/// A particle body broke into fragments at the start of the step that reports it. The parent
/// is destroyed; the fragments are new rigid bodies.
struct FractureEvent {
  BodyId parent;
  std::vector<BodyId> fragments;
  bridge::Vec3d linearMomentumBefore = bridge::Vec3d::Zero();  ///< Parent's, kg m/s.
  /// Parent's about the world origin, kg m^2/s (the sum of the fragments' is comparable).
  bridge::Vec3d angularMomentumBefore = bridge::Vec3d::Zero();
  /// Sum over fragments and debris, kg m/s.
  bridge::Vec3d linearMomentumAfter = bridge::Vec3d::Zero();
  bridge::Vec3d angularMomentumAfter = bridge::Vec3d::Zero();  ///< Sum, about the origin.
  /// Pieces kept as debris particles, not bodies (Fragment::debris: SmallFragments::Debris, or
  /// Merge with no neighbour left to join).
  std::uint32_t debrisPieces = 0;
  std::uint32_t debrisParticles = 0;  ///< Their particles.
  float debrisMass = 0.0f;            ///< Their mass, kg.
};

/// Debris of the step (hybrid/README.md, "Debris"): pieces of a fracture under
/// ClusterSettings::minFragmentParticles kept as free particles (SmallFragments::Debris) and
/// removed once their lifetime is over, in stage 1 of the step that reports them. What leaves
/// the world with them is reported here (counters only: no allocation).
struct DebrisReport {
  std::uint32_t livePieces = 0;        ///< Debris pieces in the world after the step.
  std::uint32_t liveParticles = 0;     ///< Their particles.
  std::uint32_t removedPieces = 0;     ///< Pieces removed this step.
  std::uint32_t removedParticles = 0;  ///< Their particles.
  double removedMass = 0.0;            ///< kg removed this step.
  /// Linear momentum, kg m/s, and angular momentum about the world origin, kg m^2/s, that left
  /// the world with the removed debris.
  bridge::Vec3d removedLinearMomentum = bridge::Vec3d::Zero();
  bridge::Vec3d removedAngularMomentum = bridge::Vec3d::Zero();
  /// Energy (kinetic + potential -m g.x) that left with it, J: part of EnergyLedger::commands.
  double removedEnergy = 0.0;
};

/// Where a touching pair is in its life (ContactEvent).
enum class ContactPhase : std::uint8_t {
  Begin,    ///< Touching this step, not in the previous one.
  Persist,  ///< Touching this step and the previous one.
  End       ///< Touching in the previous step, not in this one.
};

/// A pair of bodies, or a body and static geometry, that touched (hybrid/README.md, "Contact
/// events"). Pairs are keyed by body, not by representation: a body that switches keeps its
/// contacts (no End and Begin because of the switch). Rigid-rigid and rigid-static pairs come
/// from Bullet's manifolds, pairs with a particle body from the particle world's contact
/// summaries (particle-rigid through the rigid body's proxy).
struct ContactEvent {
  ContactPhase phase = ContactPhase::Begin;
  BodyId a;           ///< The body of the lower index.
  BodyId b;           ///< The other body; unset when `staticId` is set.
  StaticId staticId;  ///< The static geometry `a` touched; unset for a pair of bodies.
  /// Representations of a and b this step (b: Rigid for static geometry).
  Representation repA = Representation::Rigid, repB = Representation::Rigid;
  /// Total normal impulse the pair exchanged this step, N s (0 for End and for sensors).
  float normalImpulse = 0.0f;
  /// The whole contact impulse on a as a vector, normal and friction, N s: the momentum the
  /// pair exchanged this step (a body resting on another gets its weight times dt). Its normal
  /// part is shorter than normalImpulse where normals differ (particle lattices also touch
  /// along diagonals; a body wedged between two others).
  Vec3 impulse = Vec3::Zero();
  float depth = 0.0f;           ///< Deepest penetration this step, m (End: the last one seen).
  Vec3 point = Vec3::Zero();    ///< The deepest contact's point, m.
  Vec3 normal = Vec3::UnitY();  ///< Its unit normal, from b (or the static) into a.
  /// Contact points: particle contacts of the pair (the most in one sub-step) when a body is
  /// particles, Bullet's touching manifold points otherwise.
  std::uint32_t contacts = 0;
  bool sensor = false;  ///< One side is a sensor: an overlap, no contact response.
};

/// Wall-clock time of each stage of the last step (hybrid/README.md, Stages of the step), ms.
struct StepProfile {
  double commands = 0.0;      ///< 1. Apply queued switches and fractures.
  double rigidStep = 0.0;     ///< 2. Bullet's stepSimulation.
  double gather = 0.0;        ///< 3. Rigid proxies of bodies near particle groups.
  double particleStep = 0.0;  ///< 4. Particle sub-steps.
  double writeBack = 0.0;     ///< 5. Proxy impulses onto Bullet bodies.
  double policies = 0.0;      ///< 6. Evaluate policies, queue switches.
  double report = 0.0;        ///< 7. Cluster poses, quarantine, events.
  /// The energy ledger's samples (HybridSettings::energyLedger), which the stage times above
  /// exclude: each full sample is O(bodies + particles).
  double ledger = 0.0;
  double total = 0.0;  ///< The whole step, ledger included.
};

/// Everything the last step reported. Spans stay valid until the next step.
/// Where a step's energy went, J: the total energy of the world (kinetic + potential -m g.x +
/// elastic 1/2 C^2 / alpha of compliant links, every body and rope) sampled at the stage
/// boundaries. The stage entries add up to end - start; `external` is what changed between
/// the previous step's end and this step's start (user impulses, velocities, creations and
/// destructions). A stage that should only dissipate (contacts, coupling) shows a positive
/// entry when it made energy: see hybrid/README.md, "Energy ledger".
struct EnergyLedger {
  double start = 0.0;     ///< Before stage 1.
  double external = 0.0;  ///< Since the previous step's end (user calls between steps).
  /// Stage 1: switches, fractures and debris removal (DebrisReport::removedEnergy).
  double commands = 0.0;
  double rigidStep = 0.0;     ///< Stage 2: Bullet's step (rigid bodies, user forces on them).
  double particleStep = 0.0;  ///< Stage 4: particle sub-steps (particle bodies and ropes).
  double writeBack = 0.0;     ///< Stage 5: the particles' impulses written onto Bullet bodies.
  double end = 0.0;           ///< After the step.
  /// The body whose energy rose most in one stage this step, by how much (J), and in which
  /// stage ("commands", "rigidStep", "particleStep", "writeBack"; empty when none rose).
  BodyId largestRiseBody;
  double largestRise = 0.0;
  const char* largestRiseStage = "";
};

struct HybridStepReport {
  std::span<const SwitchEvent> switches;
  std::span<const FractureEvent> fractures;
  /// Bodies whose state turned non-finite this step. Particles: restored to their state at the
  /// start of the step with zero velocity, frozen until the user sets them again. Rigid (a
  /// non-finite Bullet body): restored to its pose at the end of the previous step with zero
  /// velocities and taken out of the Bullet world (nothing collides with it, it still answers
  /// queries) until HybridWorld::setVelocity puts it back; it cannot switch meanwhile.
  std::span<const BodyId> quarantined;
  /// Ropes whose particles turned non-finite this step: restored to their state at the start
  /// of the step with zero velocity, frozen like a quarantined particle body.
  std::span<const RopeId> quarantinedRopes;
  StepProfile profile;
  std::uint32_t liveParticles = 0;  ///< Particles in the particle world after the step.
  std::uint32_t proxies = 0;        ///< Rigid proxies used by the particle step.
  EnergyLedger energy;              ///< Energy per stage (HybridSettings::energyLedger).
  /// Contact events of the step (HybridSettings::contactEvents), ordered by a's index, then
  /// bodies by index before static geometry by index. Ends appear once, in the step after the
  /// last touch; a destroyed body's or removed static's pairs end without an event.
  std::span<const ContactEvent> contacts;
  DebrisReport debris;  ///< Debris created and removed (ClusterSettings::smallFragments).
  /// Fractures and switches left queued after this step's stage 1 by
  /// HybridSettings::maxFracturesPerStep and maxSwitchesPerStep, to be applied in later steps
  /// in the order they were queued.
  std::uint32_t deferredFractures = 0;
  std::uint32_t deferredSwitches = 0;
};

}  // namespace chimera
