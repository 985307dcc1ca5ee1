#pragma once
/// Rigid body <-> particle cluster conversions and the per-frame pose of a live cluster.
/// All functions are pure: they read a template and particle state and write values out.

#include <chimera/bridge/cluster_template.h>
#include <chimera/bridge/rigid_state.h>
#include <chimera/pbd/particle_world.h>

#include <memory>
#include <span>

namespace chimera::bridge {

/// What a conversion preserved and what it lost. Momenta are about the centre of mass (world
/// frame); "before" is the source representation, "after" the result.
struct ConversionReport {
  Vec3d linearMomentumBefore = Vec3d::Zero();   ///< kg m/s.
  Vec3d linearMomentumAfter = Vec3d::Zero();    ///< kg m/s.
  Vec3d angularMomentumBefore = Vec3d::Zero();  ///< kg m^2/s, about the centre of mass.
  Vec3d angularMomentumAfter = Vec3d::Zero();   ///< kg m^2/s, about the centre of mass.
  double kineticEnergyBefore = 0.0;             ///< J.
  double kineticEnergyAfter = 0.0;              ///< J.
  /// kineticEnergyBefore - kineticEnergyAfter, J: the vibration and deformation motion the
  /// rigid body cannot carry (bridge/README.md, "Fragments and cluster -> rigid"). Zero up to
  /// rounding for rigid -> cluster and for a rigidly moving cluster; negative means the conversion
  /// *gained* energy (a snapped-back, deformed cluster whose inertia is no longer the template's):
  /// see energyGained.
  double deformationEnergy = 0.0;
  /// Strain energy sum 1/2 (|x_a - x_b| - L)^2 / compliance of the compliant links, J: elastic
  /// energy released by snapping back (0 for hard links, whose stiffness is infinite).
  double elasticEnergy = 0.0;
  /// sum m_i |x_i - (c + R r_i)|^2 of the best rigid fit, kg m^2.
  double fitResidual = 0.0;
  /// sqrt(fitResidual / M): RMS distance of the particles from the rigid fit, m.
  double rmsFitDistance = 0.0;
  /// Iterations the rotation extraction used (0 for rigid -> cluster).
  int rotationIterations = 0;
  /// True when kineticEnergyAfter exceeds kineticEnergyBefore by more than 1e-6 relative.
  bool energyGained = false;
};

/// Places the template's particles by the body's pose, x_i = c + R r_i, with velocities
/// v_i = v + omega x (R r_i). `x` and `v` must have t.size() elements (else chimera::Error).
/// Linear and angular momentum and kinetic energy of the particles equal the body's up to
/// rounding. Allocation-free.
void placeParticles(const ClusterTemplate& t, const RigidState& s, std::span<pbd::Vec3> x,
                    std::span<pbd::Vec3> v);

/// Rigid -> cluster: a particle group definition (particles placed as by placeParticles, the
/// template's shape-matching cluster and/or links, in template link order, so a
/// pbd::BrokenLink::constraint is an index into t.links). Validates `s` (chimera::Error).
/// Fills `report` when given.
pbd::GroupDef rigidToCluster(const ClusterTemplate& t, const RigidState& s,
                             ConversionReport* report = nullptr);

/// Options of a cluster -> rigid conversion.
struct FitOptions {
  Quat warmStart = Quat::Identity();  ///< Orientation to start the rotation extraction from
                                      ///< (the body's last orientation or the last frame's).
  int maxIterations = 60;             ///< Rotation extraction iterations, >= 1.
};

/// The rigid fit of a live cluster: centre of mass and orientation.
struct ClusterFit {
  Pose pose;           ///< Centre of mass and body orientation (body -> world).
  int iterations = 0;  ///< Rotation extraction iterations used.
};

/// The body transform of a live cluster, without converting it (call it every frame, passing
/// the last frame's orientation as the warm start). Allocation-free. Throws chimera::Error on a
/// size mismatch or non-finite positions.
ClusterFit fitCluster(const ClusterTemplate& t, std::span<const pbd::Vec3> x,
                      const FitOptions& options = {});

/// Result of a cluster -> rigid conversion.
struct RigidConversion {
  RigidState state;
  ConversionReport report;
};

/// Cluster -> rigid, snapping the deformation back to the rest shape: M = sum m_i,
/// c = sum m_i x_i / M, v = sum m_i v_i / M, R by warm-started robust rotation extraction of
/// A = sum m_i (x_i - c) r_i^T, L = sum m_i (x_i - c) x (v_i - v), omega = I^-1 L with
/// I = R diag(inertia) R^T. Linear and angular momentum are exact; kinetic energy can only drop
/// for an undeformed cluster (see ConversionReport::deformationEnergy).
/// Throws chimera::Error on size mismatch, non-finite input, or fewer than 2 particles.
RigidConversion clusterToRigid(const ClusterTemplate& t, std::span<const pbd::Vec3> x,
                               std::span<const pbd::Vec3> v, const FitOptions& options = {});

/// Result of a cluster -> rigid conversion that keeps the deformation (a plastic dent).
struct DentConversion {
  RigidState state;  ///< Principal frame of the deformed particles; inertia exact for them.
  ConversionReport report;
  /// The new rest shape: offsets = the deformed particles in the new principal body frame,
  /// shape = their convex hull with margin = particle radius, links with their deformed
  /// lengths as rest lengths. Use it for the next rigid -> cluster switch of this body.
  std::shared_ptr<const ClusterTemplate> cluster;
};

/// Cluster -> rigid keeping the dent: the deformed particles become the new rest shape; the new
/// inertia is the particles' own (diagonalised), so kinetic energy never grows. Momentum is
/// exact. Throws chimera::Error as clusterToRigid, and when the deformed particles are
/// (nearly) coplanar or collinear (no solid hull: snap back instead).
DentConversion keepDent(const ClusterTemplate& t, std::span<const pbd::Vec3> x,
                        std::span<const pbd::Vec3> v, const FitOptions& options = {});

}  // namespace chimera::bridge
