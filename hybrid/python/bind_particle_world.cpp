// pbd::ParticleWorld for solver studies: groups (particles, distance, shape-matching, volume
// and attachment constraints), colliders, stepping, per-group state and queries. User-defined
// constraints (GeneralDef, a C++ callback) and rigid proxies are not exposed.
#include "bindings.h"

namespace chimera::python {
namespace {

using namespace pbd;

// A copy of the step report (its span dies with the next step).
struct PyParticleStepReport {
  std::vector<GroupHandle> quarantined;
  std::vector<BrokenLink> brokenLinks;
  std::uint32_t particleContacts = 0, colliderContacts = 0, energyGuardedIslands = 0;
};

}  // namespace

void bindParticleWorld(py::module_& m) {
  py::class_<WorldSettings>(m, "WorldSettings", "ParticleWorld configuration.")
      .def(py::init<>())
      .def_readwrite("gravity", &WorldSettings::gravity, "m/s^2.")
      .def_readwrite("substeps", &WorldSettings::substeps, "Sub-steps per step, >= 1.")
      .def_readwrite("linear_damping", &WorldSettings::linearDamping, "1/s.")
      .def_readwrite("restitution_threshold_factor", &WorldSettings::restitutionThresholdFactor,
                     "Normal speeds below this times |g| h bounce with no restitution.")
      .def_readwrite("contact_margin", &WorldSettings::contactMargin, "m.")
      .def_readwrite("pre_stabilization_iterations", &WorldSettings::preStabilizationIterations)
      .def_readwrite("pre_stabilization_tolerance", &WorldSettings::preStabilizationTolerance,
                     "m.");

  py::enum_<ColliderType>(m, "ColliderType")
      .value("Plane", ColliderType::Plane)
      .value("Box", ColliderType::Box)
      .value("Sphere", ColliderType::Sphere)
      .value("Capsule", ColliderType::Capsule)
      .value("Cylinder", ColliderType::Cylinder)
      .value("Cone", ColliderType::Cone)
      .value("ConvexHull", ColliderType::ConvexHull)
      .value("TriangleMesh", ColliderType::TriangleMesh);
  py::class_<Collider>(m, "Collider",
                       "A static shape particles collide with (m). Build one with the static "
                       "constructors; capsule, cylinder and cone lie along local Y.")
      .def(py::init<>())
      .def_readwrite("type", &Collider::type)
      .def_readwrite("pose", &Collider::pose)
      .def_readwrite("normal", &Collider::normal)
      .def_readwrite("offset", &Collider::offset)
      .def_readwrite("half_extents", &Collider::halfExtents)
      .def_readwrite("radius", &Collider::radius)
      .def_readwrite("half_height", &Collider::halfHeight)
      .def_readwrite("material", &Collider::material)
      .def_static("plane", &Collider::plane, py::arg("normal"), py::arg("offset"),
                  py::arg("material") = pbd::Material{},
                  "The half-space below normal . x = offset.")
      .def_static("box", &Collider::box, py::arg("half"), py::arg("pose"),
                  py::arg("material") = pbd::Material{})
      .def_static("sphere", &Collider::sphere, py::arg("r"), py::arg("centre"),
                  py::arg("material") = pbd::Material{})
      .def_static("capsule", &Collider::capsule, py::arg("r"), py::arg("half_height"),
                  py::arg("pose"), py::arg("material") = pbd::Material{})
      .def_static("cylinder", &Collider::cylinder, py::arg("r"), py::arg("half_height"),
                  py::arg("pose"), py::arg("material") = pbd::Material{})
      .def_static("cone", &Collider::cone, py::arg("r"), py::arg("half_height"), py::arg("pose"),
                  py::arg("material") = pbd::Material{});

  py::class_<ParticleDef>(m, "ParticleDef", "One particle of a group definition.")
      .def(py::init([](const Vec3& x, const Vec3& v, float mass, float radius, bool pinned) {
             return ParticleDef{x, v, mass, radius, pinned};
           }),
           py::arg("position") = Vec3::Zero(), py::arg("velocity") = Vec3::Zero(),
           py::arg("mass") = 1.0f, py::arg("radius") = 0.05f, py::arg("pinned") = false)
      .def_readwrite("position", &ParticleDef::position, "m, world space.")
      .def_readwrite("velocity", &ParticleDef::velocity, "m/s.")
      .def_readwrite("mass", &ParticleDef::mass, "kg, finite and > 0.")
      .def_readwrite("radius", &ParticleDef::radius, "m, finite and > 0.")
      .def_readwrite("pinned", &ParticleDef::pinned, "Kinematic: inverse mass 0.");
  py::enum_<DistanceKind>(m, "DistanceKind")
      .value("Equal", DistanceKind::Equal, "|xa - xb| = L (a rod)")
      .value("AtMost", DistanceKind::AtMost, "|xa - xb| <= L (a rope)")
      .value("AtLeast", DistanceKind::AtLeast, "|xa - xb| >= L (a strut)");
  py::class_<DistanceDef>(m, "DistanceDef", "A distance constraint between particles a and b.")
      .def(py::init([](std::uint32_t a, std::uint32_t b, float rest, DistanceKind kind,
                       float compliance) {
             DistanceDef d;
             d.a = a;
             d.b = b;
             d.restLength = rest;
             d.kind = kind;
             d.compliance = compliance;
             return d;
           }),
           py::arg("a") = 0, py::arg("b") = 0, py::arg("rest_length") = -1.0f,
           py::arg("kind") = DistanceKind::Equal, py::arg("compliance") = 0.0f)
      .def_readwrite("a", &DistanceDef::a)
      .def_readwrite("b", &DistanceDef::b)
      .def_readwrite("rest_length", &DistanceDef::restLength,
                     "m; negative: the particles' distance in the definition.")
      .def_readwrite("kind", &DistanceDef::kind)
      .def_readwrite("compliance", &DistanceDef::compliance, "m/N (inverse stiffness); 0 = hard.")
      .def_readwrite("break_force", &DistanceDef::breakForce, "N.")
      .def_readwrite("break_strain", &DistanceDef::breakStrain, "Dimensionless.");
  py::class_<ShapeMatchDef>(m, "ShapeMatchDef",
                            "A shape-matching cluster over some particles (all when empty).")
      .def(py::init([](std::vector<std::uint32_t> p, float k) {
             return ShapeMatchDef{std::move(p), k};
           }),
           py::arg("particles") = std::vector<std::uint32_t>{}, py::arg("stiffness") = 1.0f)
      .def_readwrite("particles", &ShapeMatchDef::particles)
      .def_readwrite("stiffness", &ShapeMatchDef::stiffness, "In (0, 1]; 1 = exactly rigid.");
  py::class_<VolumeDef>(m, "VolumeDef", "Tetrahedral volume constraint over four particles.")
      .def(py::init<>())
      .def_property(
          "particles",
          [](const VolumeDef& v) {
            return std::array<std::uint32_t, 4>{v.p[0], v.p[1], v.p[2], v.p[3]};
          },
          [](VolumeDef& v, const std::array<std::uint32_t, 4>& p) {
            for (int k = 0; k < 4; ++k) v.p[k] = p[std::size_t(k)];
          })
      .def_readwrite("rest_volume", &VolumeDef::restVolume, "m^3; NaN: from the definition.")
      .def_readwrite("compliance", &VolumeDef::compliance);
  py::class_<AttachmentDef>(m, "AttachmentDef", "Attaches a particle to a kinematic world target.")
      .def(py::init([](std::uint32_t p, const Vec3& t, float c) {
             return AttachmentDef{p, t, c};
           }),
           py::arg("particle") = 0, py::arg("target") = Vec3::Zero(), py::arg("compliance") = 0.0f)
      .def_readwrite("particle", &AttachmentDef::particle)
      .def_readwrite("target", &AttachmentDef::target)
      .def_readwrite("compliance", &AttachmentDef::compliance, "m/N.");
  py::class_<GroupDef>(m, "GroupDef",
                       "Everything that makes a group; constraint indices refer to `particles`. "
                       "List fields are copies on read: assign whole lists.")
      .def(py::init<>())
      .def_readwrite("particles", &GroupDef::particles)
      .def_readwrite("distances", &GroupDef::distances)
      .def_readwrite("shape_matches", &GroupDef::shapeMatches)
      .def_readwrite("volumes", &GroupDef::volumes)
      .def_readwrite("attachments", &GroupDef::attachments)
      .def_readwrite("material", &GroupDef::material)
      .def_readwrite("collide_with_groups", &GroupDef::collideWithGroups)
      .def_readwrite("collide_with_colliders", &GroupDef::collideWithColliders)
      .def_readwrite("collide_with_proxies", &GroupDef::collideWithProxies);

  py::class_<BrokenLink>(m, "BrokenLink", "A distance constraint that broke during the last step.")
      .def_readonly("group", &BrokenLink::group)
      .def_readonly("constraint", &BrokenLink::constraint)
      .def_readonly("a", &BrokenLink::a)
      .def_readonly("b", &BrokenLink::b)
      .def_readonly("force", &BrokenLink::force, "N.")
      .def_readonly("strain", &BrokenLink::strain);
  py::class_<PyParticleStepReport>(m, "ParticleStepReport", "What a ParticleWorld step found.")
      .def_readonly("quarantined", &PyParticleStepReport::quarantined,
                    "Groups restored and frozen after turning non-finite.")
      .def_readonly("broken_links", &PyParticleStepReport::brokenLinks)
      .def_readonly("particle_contacts", &PyParticleStepReport::particleContacts)
      .def_readonly("collider_contacts", &PyParticleStepReport::colliderContacts)
      .def_readonly("energy_guarded_islands", &PyParticleStepReport::energyGuardedIslands);

  using W = PyParticleWorld;
  static constexpr auto version = [](const W& w) { return w.version; };
  static constexpr auto positions = [](const W& w, GroupHandle g) { return w.get().positions(g); };
  static constexpr auto velocities = [](const W& w, GroupHandle g) {
    return w.get().velocities(g);
  };
  py::class_<W>(m, "ParticleWorld", R"doc(
The XPBD particle world: particles in groups, constraints inside groups, static colliders,
particle contacts between groups, sub-stepping (Macklin et al. 2019). Deterministic; not
thread-safe (a call from another thread while step() runs raises chimera.Error).)doc")
      .def(py::init([](const WorldSettings& s) {
             W w;
             w.world = std::make_unique<ParticleWorld>(s);
             return w;
           }),
           py::arg("settings") = WorldSettings{}, "Raises chimera.Error on invalid settings.")
      .def_property_readonly("settings", [](const W& w) { return w.get().settings(); })
      .def_property_readonly(
          "structure_version", [](const W& w) { return w.version; },
          "Advances with every add_group / remove_group (views turn stale).")
      .def(
          "add_group",
          [](W& w, const GroupDef& d) {
            const GroupHandle g = w.get("ParticleWorld.add_group").addGroup(d);
            ++w.version;
            return g;
          },
          py::arg("definition"),
          "Adds a group; raises chimera.Error naming the field and value, world unchanged.")
      .def(
          "remove_group",
          [](W& w, GroupHandle g) {
            w.get("ParticleWorld.remove_group").removeGroup(g);
            ++w.version;
          },
          py::arg("group"), "Removes a group. Views of any group turn stale.")
      .def("contains", [](const W& w, GroupHandle g) { return w.get().contains(g); })
      .def(
          "groups", [](const W& w) { return w.get().groups(); }, "Live groups in creation order.")
      .def(
          "add_collider", [](W& w, const Collider& c) { return w.get().addCollider(c); },
          py::arg("collider"))
      .def("remove_collider", [](W& w, ColliderHandle c) { w.get().removeCollider(c); })
      .def("set_collider_pose",
           [](W& w, ColliderHandle c, const Pose& p) { w.get().setColliderPose(c, p); })
      .def(
          "step",
          [](W& w, float dt) {
            const auto guard = w.busy->enter("ParticleWorld.step");
            const StepReport& r = w.world->step(dt);
            PyParticleStepReport out;
            out.quarantined = r.quarantined;
            out.brokenLinks.assign(r.brokenLinks.begin(), r.brokenLinks.end());
            out.particleContacts = r.particleContacts;
            out.colliderContacts = r.colliderContacts;
            out.energyGuardedIslands = r.energyGuardedIslands;
            return out;
          },
          py::arg("dt"), py::call_guard<py::gil_scoped_release>(),
          "Advances by dt s (finite, >= 1e-6, else chimera.Error). The GIL is released.")
      .def(
          "particle_count", [](const W& w) { return w.get().particleCount(); },
          "Total live particles.")
      .def("particle_count", [](const W& w, GroupHandle g) { return w.get().particleCount(g); })
      .def(
          "positions",
          [](py::object self, GroupHandle g) {
            return makeView<W>(self, g, positions, version,
                               "the positions of a ParticleWorld group");
          },
          py::arg("group"), "Positions (m) of the group's particles, a ParticleView.")
      .def(
          "velocities",
          [](py::object self, GroupHandle g) {
            return makeView<W>(self, g, velocities, version,
                               "the velocities of a ParticleWorld group");
          },
          py::arg("group"), "Velocities (m/s), a ParticleView.")
      .def("masses",
           [](const W& w, GroupHandle g) {
             auto s = w.get().masses(g);
             return std::vector<float>(s.begin(), s.end());
           })
      .def("inverse_masses",
           [](const W& w, GroupHandle g) {
             auto s = w.get().inverseMasses(g);
             return std::vector<float>(s.begin(), s.end());
           })
      .def("radii",
           [](const W& w, GroupHandle g) {
             auto s = w.get().radii(g);
             return std::vector<float>(s.begin(), s.end());
           })
      .def(
          "set_positions",
          [](W& w, GroupHandle g, const Points& x) { w.get().setPositions(g, toVectors(x)); },
          py::arg("group"), py::arg("positions"), "n x 3; sizes must match, values finite.")
      .def(
          "set_velocities",
          [](W& w, GroupHandle g, const Points& v) { w.get().setVelocities(g, toVectors(v)); },
          py::arg("group"), py::arg("velocities"))
      .def(
          "apply_impulse",
          [](W& w, GroupHandle g, std::uint32_t i, const Vec3& j) {
            w.get().applyImpulse(g, i, j);
          },
          py::arg("group"), py::arg("particle"), py::arg("impulse"), "N s to one particle.")
      .def("set_attachment_target", [](W& w, GroupHandle g, std::uint32_t a,
                                       const Vec3& t) { w.get().setAttachmentTarget(g, a, t); })
      .def(
          "contact_count", [](const W& w, GroupHandle g) { return w.get().contactCount(g); },
          "Contacts in the last sub-step of the last step (0: free flight).")
      .def("is_quarantined", [](const W& w, GroupHandle g) { return w.get().isQuarantined(g); })
      .def(
          "mass", [](const W& w, GroupHandle g) { return w.get().mass(g); }, "kg.")
      .def(
          "center_of_mass", [](const W& w, GroupHandle g) { return w.get().centerOfMass(g); }, "m.")
      .def(
          "linear_momentum", [](const W& w, GroupHandle g) { return w.get().linearMomentum(g); },
          "kg m/s.")
      .def(
          "angular_momentum",
          [](const W& w, GroupHandle g, std::optional<Vec3> about) {
            return about ? w.get().angularMomentum(g, *about) : w.get().angularMomentum(g);
          },
          py::arg("group"), py::arg("about") = py::none(),
          "kg m^2/s about `about` (default: the group's centre of mass).")
      .def(
          "kinetic_energy", [](const W& w, GroupHandle g) { return w.get().kineticEnergy(g); },
          "J.")
      .def(
          "elastic_energy", [](const W& w, GroupHandle g) { return w.get().elasticEnergy(g); },
          "J in the compliant links.")
      .def("bounds", [](const W& w, GroupHandle g) { return w.get().bounds(g); })
      .def(
          "distance_force",
          [](const W& w, GroupHandle g, std::uint32_t c) { return w.get().distanceForce(g, c); },
          "N.")
      .def("is_broken",
           [](const W& w, GroupHandle g, std::uint32_t c) { return w.get().isBroken(g, c); })
      .def(
          "shape_match_rotation",
          [](const W& w, GroupHandle g, std::uint32_t c) {
            return quatToArray(w.get().shapeMatchRotation(g, c));
          },
          "(w, x, y, z).")
      .def(
          "shape_match_residual",
          [](const W& w, GroupHandle g, std::uint32_t c) {
            return w.get().shapeMatchResidual(g, c);
          },
          "kg m^2.");
}

}  // namespace chimera::python
