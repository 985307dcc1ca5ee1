#pragma once
/// Sampling a shape into particles whose mass, centre of mass and inertia equal the rigid
/// body's exactly, plus the constraint topology of the cluster: a ClusterTemplate, computed once
/// per shape, mass properties and settings, immutable and shared between every body and every
/// switch that uses it.

#include <chimera/bridge/rigid_state.h>
#include <chimera/bridge/shape_desc.h>
#include <chimera/pbd/collider.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace chimera::bridge {

/// Which constraints hold a cluster together.
enum class ClusterModel : std::uint8_t {
  ShapeMatching,    ///< One shape-matching cluster over all particles (rigid or soft).
  DistanceNetwork,  ///< Lattice links (neighbours and diagonals), XPBD with compliance.
  Both              ///< Both of the above.
};

/// How to sample and connect a cluster. Defaults: a rigid shape-matching cluster of particles of
/// radius 5 cm on a lattice of spacing 2 * radius.
struct ClusterSettings {
  float particleRadius = 0.05f;  ///< m, > 0: collision radius; the lattice spacing is 2 radii.
  ClusterModel model = ClusterModel::ShapeMatching;
  float shapeMatchStiffness = 1.0f;  ///< In (0, 1]; 1 = rigid every sub-step.
  bool diagonalLinks = true;    ///< Distance network: face, edge and body diagonals (else faces).
  float linkCompliance = 0.0f;  ///< m/N, >= 0; 0 = hard links.
  bool breakable = false;       ///< Links break above breakForce or breakStrain (fracture).
  float breakForce = std::numeric_limits<float>::infinity();   ///< N, > 0.
  float breakStrain = std::numeric_limits<float>::infinity();  ///< Dimensionless, > 0.
  std::uint32_t maxParticles = 200000;  ///< Sampling beyond this throws (radius too small).
  pbd::Material material;               ///< Surface material of the particle group.
};

/// A distance link of the cluster's lattice. Rest length in metres (after the inertia map).
struct ClusterLink {
  std::uint32_t a = 0, b = 0;
  float restLength = 0.0f;
};

/// The shared, immutable sampling of a shape. Rest offsets are in the body frame with the
/// centre of mass at the origin, and satisfy exactly (up to float rounding):
///   sum m_i = mass,  sum m_i r_i = 0,  sum m_i (|r_i|^2 Id - r_i r_i^T) = diag(inertia).
struct ClusterTemplate {
  ShapeDesc shape;                     ///< The shape it was sampled from (or a hull, for a dent).
  MassProperties massProperties;       ///< The inertia it reproduces.
  ClusterSettings settings;            ///< Settings it was built with.
  std::vector<pbd::Vec3> restOffsets;  ///< r_i, m, body frame.
  std::vector<float> masses;           ///< m_i, kg (all equal when sampled from a shape).
  std::vector<ClusterLink> links;      ///< Empty unless the model has a distance network.
  /// Shift applied to the raw lattice to put its centroid on the centre of mass, m (non-zero
  /// when the body's centre of mass is not the shape's centroid, e.g. a Bullet compound).
  pbd::Vec3 samplingShift = pbd::Vec3::Zero();
  /// The symmetric map T = S*^(1/2) S^(-1/2) applied to the shifted lattice (PHYSICS.md 7).
  Mat3 inertiaMap = Mat3::Identity();

  /// Number of particles.
  std::size_t size() const { return restOffsets.size(); }
};

/// Samples `shape` on a cell-centred lattice (spacing 2 * particleRadius, at least two layers
/// along every axis: thin boxes get a finer spacing across their thickness), keeps the points
/// inside the core geometry, then shifts and linearly maps them so mass, centre of mass and the
/// full inertia tensor equal `mass` exactly (PHYSICS.md section 7). Deterministic.
/// Throws chimera::Error on an invalid shape or settings, on inertia that violates the triangle
/// inequality, when the shape is smaller than one particle (largest half extent below the
/// radius) or too thin to give a three-dimensional sample, and when more than maxParticles
/// particles would be needed.
std::shared_ptr<const ClusterTemplate> buildClusterTemplate(const ShapeDesc& shape,
                                                            const MassProperties& mass,
                                                            const ClusterSettings& settings = {});

/// Point inertia sum m_i (|r_i|^2 Id - r_i r_i^T) of the template's rest offsets, double
/// precision, kg m^2 (about the origin of the body frame).
Eigen::Matrix3d particleInertia(const ClusterTemplate& t);

}  // namespace chimera::bridge
