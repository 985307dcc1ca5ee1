// Value types: math (Aabb, Pose), ids, materials, policies, shapes and cluster settings.
// Docstrings follow the C++ `///` comments of the headers they come from.
#include "bindings.h"

#include <sstream>

namespace chimera::python {
namespace {

template <class Tag>
void bindHandle(py::module_& m, const char* name, const char* doc) {
  using H = Handle<Tag>;
  py::class_<H>(m, name, doc)
      .def(py::init<>(), "An unset id (refused by every call that takes one).")
      .def_readonly("index", &H::index)
      .def_readonly("generation", &H::generation)
      .def("is_set", &H::isSet,
           "False for a default-constructed id (says nothing about staleness: ask the world).")
      .def("__eq__", [](const H& a, const H& b) { return a == b; })
      .def("__hash__",
           [](const H& h) {
             return std::hash<std::uint64_t>()((std::uint64_t(h.index) << 32) | h.generation);
           })
      .def("__repr__", [name](const H& h) {
        std::ostringstream s;
        s << name << "(index=" << h.index << ", generation=" << h.generation << ")";
        return s.str();
      });
}

py::array_t<float> poseMatrix(const Pose& p) {
  py::array_t<float> a({4, 4});
  auto r = a.mutable_unchecked<2>();
  const Eigen::Matrix3f R = p.orientation.normalized().toRotationMatrix();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      r(i, j) = i < 3 ? (j < 3 ? R(i, j) : p.position[i]) : (j < 3 ? 0.0f : 1.0f);
  return a;
}

}  // namespace

void bindTypes(py::module_& m) {
  py::class_<Aabb>(m, "Aabb", "Axis-aligned bounding box in world space (m). Empty when min > max.")
      .def(py::init<>())
      .def(py::init([](const Vec3& lo, const Vec3& hi) {
             return Aabb{lo, hi};
           }),
           py::arg("min"), py::arg("max"))
      .def_readwrite("min", &Aabb::min)
      .def_readwrite("max", &Aabb::max)
      .def("empty", &Aabb::empty, "True when the box contains no point.")
      .def("__repr__", [](const Aabb& b) {
        std::ostringstream s;
        s << "Aabb(min=[" << b.min.transpose() << "], max=[" << b.max.transpose() << "])";
        return s.str();
      });

  py::class_<Pose>(m, "Pose",
                   "A rigid placement: world position (m) and orientation, a unit quaternion "
                   "given as a numpy array (w, x, y, z).")
      .def(py::init([](const Vec3& position,
                       const py::array_t<float, py::array::c_style | py::array::forcecast>& q) {
             return Pose{position, quatFromArray(q, "Pose.orientation")};
           }),
           py::arg("position") = Vec3::Zero(),
           py::arg("orientation") = quatToArray(Quat::Identity()))
      .def_readwrite("position", &Pose::position, "m, float32 array of 3.")
      .def_property(
          "orientation", [](const Pose& p) { return quatToArray(p.orientation); },
          [](Pose& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& q) {
            p.orientation = quatFromArray(q, "Pose.orientation");
          },
          "Unit quaternion (w, x, y, z), a new array on each read.")
      .def("matrix", &poseMatrix, "The 4 x 4 homogeneous matrix (body to world).")
      .def("__repr__", [](const Pose& p) {
        std::ostringstream s;
        s << "Pose(position=[" << p.position.transpose() << "], orientation=[" << p.orientation.w()
          << " " << p.orientation.vec().transpose() << "])";
        return s.str();
      });

  bindHandle<BodyTag>(m, "BodyId",
                      "Identity of a body for its whole life (index + generation): valid across "
                      "switches, stale once the body is destroyed.");
  bindHandle<StaticTag>(m, "StaticId",
                        "Identity of a piece of static geometry (stale once removed).");
  bindHandle<RopeTag>(m, "RopeId", "Identity of a rope (stale once destroyed).");
  bindHandle<JointTag>(m, "JointId", "Identity of a joint (stale once removed).");
  bindHandle<pbd::GroupTag>(m, "GroupHandle", "A particle group of a ParticleWorld.");
  bindHandle<pbd::ColliderTag>(m, "ColliderHandle", "A static collider of a ParticleWorld.");

  py::enum_<Representation>(m, "Representation", "How a body is simulated right now.")
      .value("Rigid", Representation::Rigid, "A btRigidBody in the Bullet world.")
      .value("Particles", Representation::Particles, "A particle group in the particle world.");

  py::class_<Material>(m, "Material",
                       "Surface material of bodies, statics and ropes, used by both "
                       "representations; a pair combines by product (Bullet's rules).")
      .def(py::init([](float friction, float restitution) {
             return Material{friction, restitution};
           }),
           py::arg("friction") = 0.5f, py::arg("restitution") = 0.0f)
      .def_readwrite("friction", &Material::friction, "Coulomb coefficient, finite, >= 0.")
      .def_readwrite("restitution", &Material::restitution, "In [0, 1].");

  py::class_<pbd::Material>(m, "ParticleMaterial",
                            "The particle solver's material (ParticleWorld groups and colliders).")
      .def(py::init([](float s, float k, float e) {
             return pbd::Material{s, k, e};
           }),
           py::arg("static_friction") = 0.5f, py::arg("kinetic_friction") = 0.4f,
           py::arg("restitution") = 0.0f)
      .def_readwrite("static_friction", &pbd::Material::staticFriction,
                     "mu_s: a contact sticks while |dx_t| < mu_s * depth.")
      .def_readwrite("kinetic_friction", &pbd::Material::kineticFriction,
                     "mu_k: sliding contacts lose mu_k * depth of tangential motion.")
      .def_readwrite("restitution", &pbd::Material::restitution,
                     "e: normal speed after a bounce is e times the speed before.");

  // ---- policies ----
  py::class_<ImpactPolicy>(m, "ImpactPolicy",
                           "A Bullet contact whose applied impulse exceeds `threshold` turns the "
                           "rigid body into particles at the next step boundary.")
      .def(py::init<>())
      .def_readwrite("enabled", &ImpactPolicy::enabled)
      .def_readwrite("threshold", &ImpactPolicy::threshold, "N s, finite, > 0.");
  py::class_<RestPolicy>(m, "RestPolicy",
                         "A particle body that moved rigidly and slowly for `frames` steps turns "
                         "rigid (residual m, strain_rate m/s, speed m/s; hysteresis).")
      .def(py::init<>())
      .def_readwrite("enabled", &RestPolicy::enabled)
      .def_readwrite("residual", &RestPolicy::residual, "m, > 0.")
      .def_readwrite("strain_rate", &RestPolicy::strainRate, "m/s, > 0.")
      .def_readwrite("speed", &RestPolicy::speed, "m/s, > 0.")
      .def_readwrite("frames", &RestPolicy::frames, ">= 1.");
  py::class_<FracturePolicy>(m, "FracturePolicy",
                             "When links of a particle body break, its connected components "
                             "become new rigid bodies (a FractureEvent names them).")
      .def(py::init<>())
      .def_readwrite("enabled", &FracturePolicy::enabled)
      .def_readwrite("min_particles_for_template", &FracturePolicy::minParticlesForTemplate,
                     "Smaller fragments become rigid bodies that can never turn to particles.");
  py::class_<Policies>(m, "Policies", "Which policies act on a body; they compose.")
      .def(py::init<>())
      .def_readwrite("impact", &Policies::impact)
      .def_readwrite("rest", &Policies::rest)
      .def_readwrite("fracture", &Policies::fracture)
      .def_readwrite("region_of_interest", &Policies::regionOfInterest,
                     "Inside a world region: particles; outside: rigid.")
      .def_readwrite("budget", &Policies::budget,
                     "Counts against (and may be rigidified by) the particle budget.");

  // ---- shapes ----
  using bridge::ShapeDesc;
  using bridge::ShapeType;
  py::enum_<ShapeType>(m, "ShapeType")
      .value("Box", ShapeType::Box)
      .value("Sphere", ShapeType::Sphere)
      .value("Capsule", ShapeType::Capsule)
      .value("Cylinder", ShapeType::Cylinder)
      .value("Cone", ShapeType::Cone)
      .value("ConvexHull", ShapeType::ConvexHull)
      .value("Compound", ShapeType::Compound)
      .value("TriangleMesh", ShapeType::TriangleMesh);
  // Declared before either is defined: each one's signatures name the other.
  py::class_<bridge::ShapeChild> shapeChild(m, "ShapeChild",
                                            "A convex child of a compound, placed in its frame.");
  py::class_<ShapeDesc> shapeDesc(m, "ShapeDesc", R"doc(
A collision shape in the body frame (origin at the centre of mass), dimensions in m. Only the
fields of its `type` are read. Box and Cylinder dimensions are the outer size; Sphere and Capsule
are all margin; Cone and ConvexHull are the core geometry, the collision surface `margin`
further out. Build one with the static constructors (ShapeDesc.box(...), ...).)doc");
  shapeChild
      .def(py::init([](const Pose& p, const ShapeDesc& s) {
             return bridge::ShapeChild{p, s};
           }),
           py::arg("pose"), py::arg("shape"))
      .def_readwrite("pose", &bridge::ShapeChild::pose)
      .def_readwrite("shape", &bridge::ShapeChild::shape);
  shapeDesc.def(py::init<>())
      .def_readwrite("type", &ShapeDesc::type)
      .def_readwrite("half_extents", &ShapeDesc::halfExtents, "Box: half sizes, each > 0.")
      .def_readwrite("radius", &ShapeDesc::radius, "Sphere, Capsule, Cylinder, Cone base, > 0.")
      .def_readwrite("half_height", &ShapeDesc::halfHeight,
                     "Capsule: half segment length (>= 0); Cylinder, Cone: half height.")
      .def_readwrite("axis", &ShapeDesc::axis, "Capsule, Cylinder, Cone: 0, 1 or 2 (X, Y, Z).")
      .def_readwrite("margin", &ShapeDesc::margin, "Bullet collision margin, >= 0.")
      .def_property(
          "points", [](const ShapeDesc& s) { return toArray(s.points); },
          [](ShapeDesc& s, const Points& p) { s.points = toVectors(p); },
          "ConvexHull points; TriangleMesh vertices (n x 3, a copy on each read).")
      .def_readwrite("triangles", &ShapeDesc::triangles,
                     "TriangleMesh: closed, counter-clockwise seen from outside (list of triples).")
      .def_readwrite("children", &ShapeDesc::children,
                     "Compound: convex children (a copy on read).")
      .def_static("box", &ShapeDesc::box, py::arg("half"), "A box of half extents `half`.")
      .def_static("sphere", &ShapeDesc::sphere, py::arg("r"), "A sphere of radius `r`.")
      .def_static("capsule", &ShapeDesc::capsule, py::arg("r"), py::arg("half_height"),
                  py::arg("axis") = 1,
                  "A segment of half length `half_height` along `axis`, inflated by `r`.")
      .def_static("cylinder", &ShapeDesc::cylinder, py::arg("r"), py::arg("half_height"),
                  py::arg("axis") = 1, "A solid cylinder along `axis`.")
      .def_static("cone", &ShapeDesc::cone, py::arg("r"), py::arg("half_height"),
                  py::arg("axis") = 1,
                  "A cone of base radius `r` centred on its half height, apex at +half_height "
                  "along `axis`.")
      .def_static(
          "convex_hull",
          [](const Points& p, float margin) { return ShapeDesc::convexHull(toVectors(p), margin); },
          py::arg("points"), py::arg("margin") = 0.04f,
          "The convex hull of `points` (n x 3, at least 4, not coplanar), inflated by `margin`.")
      .def_static("compound", &ShapeDesc::compound, py::arg("children"),
                  "A union of convex children placed by their poses.")
      .def_static(
          "triangle_mesh",
          [](const Points& v, std::vector<std::array<std::uint32_t, 3>> t) {
            return ShapeDesc::triangleMesh(toVectors(v), std::move(t));
          },
          py::arg("vertices"), py::arg("triangles"), "A closed triangle mesh.")
      .def(
          "validate", [](const ShapeDesc& s) { bridge::validate(s); },
          "Raises chimera.Error naming the field unless the shape is well formed.")
      .def("local_bounds", &bridge::localBounds,
           "Bounds of the collision surface in the shape's frame.");

  // ---- clusters ----
  using bridge::ClusterModel;
  using bridge::ClusterSettings;
  py::enum_<ClusterModel>(m, "ClusterModel", "Which constraints hold a cluster together.")
      .value("ShapeMatching", ClusterModel::ShapeMatching)
      .value("DistanceNetwork", ClusterModel::DistanceNetwork)
      .value("Both", ClusterModel::Both);
  py::enum_<bridge::SamplingPath>(m, "SamplingPath", "How a template met the mass moments.")
      .value("MomentMatchedMasses", bridge::SamplingPath::MomentMatchedMasses)
      .value("PositiveMasses", bridge::SamplingPath::PositiveMasses)
      .value("BlendedMap", bridge::SamplingPath::BlendedMap);
  py::enum_<bridge::SmallFragments>(
      m, "SmallFragments", "What a fracture does with pieces under min_fragment_particles.")
      .value("Merge", bridge::SmallFragments::Merge, "Join the largest neighbour.")
      .value("Debris", bridge::SmallFragments::Debris,
             "Free debris particles, removed after debris_lifetime.");
  py::class_<bridge::PreFracture>(m, "PreFracture",
                                  "Voronoi pre-fracture: pieces by nearest seed, links across "
                                  "pieces break at weakening x the limits.")
      .def(py::init<>())
      .def_readwrite("seeds", &bridge::PreFracture::seeds, "m, body frame.")
      .def_readwrite("pieces", &bridge::PreFracture::pieces,
                     "Seeds by farthest point sampling when seeds is empty (0, 1: off).")
      .def_readwrite("weakening", &bridge::PreFracture::weakening, "In (0, 1].");
  py::class_<ClusterSettings>(m, "ClusterSettings",
                              "How a body is sampled into particles and connected (defaults: a "
                              "rigid shape-matching cluster of 5 cm particles).")
      .def(py::init<>())
      .def_readwrite("particle_radius", &ClusterSettings::particleRadius,
                     "m, > 0; the lattice spacing is 2 radii (lowered for thin bodies).")
      .def_readwrite("model", &ClusterSettings::model)
      .def_readwrite("shape_match_stiffness", &ClusterSettings::shapeMatchStiffness, "In (0, 1].")
      .def_readwrite("diagonal_links", &ClusterSettings::diagonalLinks)
      .def_readwrite("link_compliance", &ClusterSettings::linkCompliance, "m/N, >= 0.")
      .def_readwrite("breakable", &ClusterSettings::breakable,
                     "Links break above break_force or break_strain (fracture).")
      .def_readwrite("break_force", &ClusterSettings::breakForce, "N, > 0.")
      .def_readwrite("break_strain", &ClusterSettings::breakStrain, "Dimensionless, > 0.")
      .def_readwrite("max_particles", &ClusterSettings::maxParticles)
      .def_readwrite("min_fragment_particles", &ClusterSettings::minFragmentParticles,
                     "Fracture pieces of fewer particles merge (or become debris).")
      .def_readwrite("small_fragments", &ClusterSettings::smallFragments)
      .def_readwrite("debris_lifetime", &ClusterSettings::debrisLifetime, "s, > 0.")
      .def_readwrite("pre_fracture", &ClusterSettings::preFracture)
      .def_readwrite("material", &ClusterSettings::material,
                     "Ignored by HybridWorld (the body's material is used).");
  py::class_<bridge::MassProperties>(m, "MassProperties",
                                     "Mass (kg) and principal inertia (kg m^2).")
      .def(py::init<>())
      .def_readwrite("mass", &bridge::MassProperties::mass)
      .def_readwrite("inertia", &bridge::MassProperties::inertia);
  py::class_<bridge::ClusterTemplate, std::shared_ptr<bridge::ClusterTemplate>>(
      m, "ClusterTemplate",
      "The shared, immutable particle sampling of a shape: rest offsets (body frame) and masses "
      "whose mass, centre of mass and inertia equal the body's.")
      .def_readonly("shape", &bridge::ClusterTemplate::shape)
      .def_readonly("mass_properties", &bridge::ClusterTemplate::massProperties)
      .def_readonly("settings", &bridge::ClusterTemplate::settings)
      .def_property_readonly(
          "rest_offsets", [](const bridge::ClusterTemplate& t) { return toArray(t.restOffsets); },
          "r_i, m, body frame (n x 3 copy).")
      .def_readonly("masses", &bridge::ClusterTemplate::masses, "m_i, kg.")
      .def_property_readonly("link_count",
                             [](const bridge::ClusterTemplate& t) { return t.links.size(); })
      .def_readonly("sampling_path", &bridge::ClusterTemplate::samplingPath)
      .def_readonly("surface_overshoot", &bridge::ClusterTemplate::surfaceOvershoot, "m.")
      .def("__len__", &bridge::ClusterTemplate::size);

  py::class_<bridge::ConversionReport>(m, "ConversionReport",
                                       "What a conversion preserved and lost (momenta about the "
                                       "centre of mass, world frame; before = source).")
      .def_readonly("linear_momentum_before", &bridge::ConversionReport::linearMomentumBefore)
      .def_readonly("linear_momentum_after", &bridge::ConversionReport::linearMomentumAfter)
      .def_readonly("angular_momentum_before", &bridge::ConversionReport::angularMomentumBefore)
      .def_readonly("angular_momentum_after", &bridge::ConversionReport::angularMomentumAfter)
      .def_readonly("kinetic_energy_before", &bridge::ConversionReport::kineticEnergyBefore)
      .def_readonly("kinetic_energy_after", &bridge::ConversionReport::kineticEnergyAfter)
      .def_readonly("deformation_energy", &bridge::ConversionReport::deformationEnergy,
                    "J, before - after: the motion a rigid body cannot carry.")
      .def_readonly("elastic_energy", &bridge::ConversionReport::elasticEnergy)
      .def_readonly("fit_residual", &bridge::ConversionReport::fitResidual)
      .def_readonly("rms_fit_distance", &bridge::ConversionReport::rmsFitDistance)
      .def_readonly("rotation_iterations", &bridge::ConversionReport::rotationIterations)
      .def_readonly("energy_gained", &bridge::ConversionReport::energyGained);
}

}  // namespace chimera::python
