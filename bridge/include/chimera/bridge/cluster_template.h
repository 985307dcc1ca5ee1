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

/// Voronoi pre-fracture (bridge/README.md, "Pre-fracture"): the particles are grouped into
/// pieces by their nearest seed (lattice positions in the body frame, before any inertia map),
/// and the links between two pieces break at `weakening` times ClusterSettings::breakForce and
/// breakStrain, so a hard hit cracks the body along the pieces' faces first: a few chunks, not
/// powder. Needs a distance network (ClusterModel::DistanceNetwork or Both) and `breakable`.
struct PreFracture {
  /// Seeds, m, body frame (the frame of the ShapeDesc). When set, `pieces` is ignored.
  std::vector<pbd::Vec3> seeds;
  /// When `seeds` is empty: this many seeds chosen among the lattice points by farthest point
  /// sampling (the first is the point farthest from the lattice centroid, each next one the
  /// point farthest from those chosen; ties: lowest index), so the same body always gets the
  /// same pieces. 0 and 1: no pre-fracture. More than the particles: one piece per particle.
  std::uint32_t pieces = 0;
  /// In (0, 1]: links across pieces break at weakening * breakForce and
  /// weakening * breakStrain; links inside a piece at breakForce and breakStrain.
  float weakening = 0.2f;
  /// True when the settings ask for pieces.
  bool enabled() const { return !seeds.empty() || pieces > 1; }
};

/// What splitFragments does with a piece of fewer than ClusterSettings::minFragmentParticles.
enum class SmallFragments : std::uint8_t {
  /// It joins its largest neighbour; with none (it flew apart) it is debris, as below, when
  /// another piece reaches the minimum (bridge/README.md, "Minimum fragment size").
  Merge,
  /// It stays as debris: free particles (no links, never a rigid body) that HybridWorld removes
  /// after ClusterSettings::debrisLifetime (hybrid/README.md, "Debris").
  Debris
};

/// How to sample and connect a cluster. Defaults: a rigid shape-matching cluster of particles of
/// radius 5 cm on a lattice of spacing 2 * radius.
struct ClusterSettings {
  /// m, > 0: collision radius; the lattice spacing is 2 radii. The largest radius used: where
  /// the body's inertia cannot be met with every sphere inside at this radius (a thin body),
  /// the sampler takes the first of r 0.85^k, k <= 6, that can (the template's settings hold
  /// the radius used).
  float particleRadius = 0.05f;
  ClusterModel model = ClusterModel::ShapeMatching;
  float shapeMatchStiffness = 1.0f;  ///< In (0, 1]; 1 = rigid every sub-step.
  bool diagonalLinks = true;    ///< Distance network: face, edge and body diagonals (else faces).
  float linkCompliance = 0.0f;  ///< m/N, >= 0; 0 = hard links.
  bool breakable = false;       ///< Links break above breakForce or breakStrain (fracture).
  float breakForce = std::numeric_limits<float>::infinity();   ///< N, > 0.
  float breakStrain = std::numeric_limits<float>::infinity();  ///< Dimensionless, > 0.
  std::uint32_t maxParticles = 200000;  ///< Sampling beyond this throws (radius too small).
  /// Fracture (splitFragments): a piece of fewer particles than this is merged into the largest
  /// piece it is still next to (bridge/README.md, "Fragments"); one that has already flown apart
  /// from every piece becomes debris (as with SmallFragments::Debris) when some piece reaches the
  /// minimum, so no single-particle fragments fly off. 0 and 1: every piece is kept.
  std::uint32_t minFragmentParticles = 1;
  /// What happens to pieces under minFragmentParticles: merged (default) or debris.
  SmallFragments smallFragments = SmallFragments::Merge;
  /// s, finite and > 0: how long debris particles live before HybridWorld removes them.
  float debrisLifetime = 1.0f;
  /// Voronoi pre-fracture (off by default).
  PreFracture preFracture;
  pbd::Material material;  ///< Surface material of the particle group.
};

/// A distance link of the cluster's lattice. Rest length in metres (after the inertia map).
struct ClusterLink {
  std::uint32_t a = 0, b = 0;
  float restLength = 0.0f;
  /// The link joins two pre-fracture pieces (ClusterTemplate::pieces): it breaks at
  /// PreFracture::weakening times the cluster's breakForce and breakStrain.
  bool acrossPieces = false;
};

/// How buildClusterTemplate met the moments (see bridge/README.md, "Sampling").
enum class SamplingPath : std::uint8_t {
  /// Lattice positions untouched, masses m_i = m0 (1 + d.r_i + r_i^T A r_i) from the 10x10
  /// linear moment system (all m_i >= 1e-3 of the mean).
  MomentMatchedMasses,
  /// Lattice positions untouched, masses m_i = m0 exp(c.phi(r_i)) (phi: the 10 monomials of
  /// degree <= 2), the maximum-entropy positive solution of the same 10 equations; used when
  /// the quadratic masses are not all >= 1e-3 of the mean.
  PositiveMasses,
  /// No positive masses exist for the lattice (the target inertia needs more spread than points
  /// inside the surface have, e.g. Bullet's bounding-box inertia of a capsule, cone or hull):
  /// positions blended towards the inertia map, r_i = ((1 - b) Id + b T) p_i - b T p_mean, with
  /// the smallest blend b (to 1/4096) for which positive masses exist. Exact inertia; particle
  /// spheres may cross the surface by surfaceOvershoot.
  BlendedMap
};

/// The shared, immutable sampling of a shape. Rest offsets are in the body frame with the
/// centre of mass at the origin, and satisfy exactly (up to float rounding):
///   sum m_i = mass,  sum m_i r_i = 0,  sum m_i (|r_i|^2 Id - r_i r_i^T) = diag(inertia).
struct ClusterTemplate {
  ShapeDesc shape;                     ///< The shape it was sampled from (or a hull, for a dent).
  MassProperties massProperties;       ///< The inertia it reproduces.
  ClusterSettings settings;            ///< Settings it was built with.
  std::vector<pbd::Vec3> restOffsets;  ///< r_i, m, body frame.
  /// m_i, kg. Not equal in general: sampled templates weight the particles so the moments are
  /// exact with the particles at their lattice positions (samplingPath).
  std::vector<float> masses;
  std::vector<ClusterLink> links;  ///< Empty unless the model has a distance network.
  /// Pre-fracture piece of each particle (ClusterSettings::preFracture), pieces numbered in
  /// the order of their seeds; empty without pre-fracture. A piece whose seed is nearest to no
  /// particle has no particles.
  std::vector<std::uint32_t> pieces;
  /// The seeds of the pieces (the user's, or those farthest point sampling chose), m, in the
  /// frame of the shape; empty without pre-fracture and in fragments' templates (their pieces
  /// carry over, the seeds' frame does not).
  std::vector<pbd::Vec3> pieceSeeds;
  /// The affine map from the raw lattice points p_i (body frame, the frame of the shape) to the
  /// rest offsets: r_i = inertiaMap p_i + samplingShift. Identity and zero on the mass paths
  /// (positions stay where the lattice put them, inside the surface; the masses put the centre
  /// of mass at the origin); on BlendedMap inertiaMap = (1 - b) Id + b T with
  /// T = S*^(1/2) S^(-1/2) (bridge/README.md, "Sampling") and samplingShift = -b T p_mean (p_mean:
  /// the unweighted lattice centroid).
  pbd::Vec3 samplingShift = pbd::Vec3::Zero();
  Mat3 inertiaMap = Mat3::Identity();                             ///< See samplingShift.
  SamplingPath samplingPath = SamplingPath::MomentMatchedMasses;  ///< How the moments were met.
  float mapBlend = 0.0f;  ///< b of BlendedMap, in (0, 1]; 0 on the mass paths.
  /// max_i (particleRadius - depth of r_i below the collision surface), clamped at 0, m: how far
  /// the deepest-protruding particle sphere crosses the surface (0: every sphere inside). Inside a
  /// compound the depth used is the deepest child's (a lower bound: conservative).
  float surfaceOvershoot = 0.0f;

  /// Number of particles.
  std::size_t size() const { return restOffsets.size(); }
};

/// Samples `shape` on a lattice whose points lie inside the core geometry at a depth of at least
/// particleRadius below the collision surface (nodes from r to extent - r per axis, spacing at
/// most 2 * particleRadius), so every particle sphere is inside the body; then solves for
/// particle masses so mass, centre of mass and the full inertia tensor equal `mass` exactly
/// (samplingPath says how), lowering the radius when that radius cannot (see
/// ClusterSettings::particleRadius). A shape thinner than two particle diameters along an axis is
/// sampled on a cell-centred lattice of its core (at least two layers, thin boxes get a finer
/// spacing across their thickness), whose spheres cross the surface. Deterministic.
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
