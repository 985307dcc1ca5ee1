// HybridWorld: settings, body and rope definitions, the world's calls and queries, and its step
// report (switch and fracture events, profile, energy ledger) as copies that outlive the step.
#include "bindings.h"

namespace chimera::python {
namespace {

// HybridStepReport with its spans copied (they die with the next step).
struct PyStepReport {
  std::vector<SwitchEvent> switches;
  std::vector<FractureEvent> fractures;
  std::vector<BodyId> quarantined;
  std::vector<RopeId> quarantinedRopes;
  StepProfile profile;
  std::uint32_t liveParticles = 0, proxies = 0;
  EnergyLedger energy;
  std::string largestRiseStage;
};

PyStepReport copyReport(const HybridStepReport& r) {
  PyStepReport out;
  out.switches.assign(r.switches.begin(), r.switches.end());
  out.fractures.assign(r.fractures.begin(), r.fractures.end());
  out.quarantined.assign(r.quarantined.begin(), r.quarantined.end());
  out.quarantinedRopes.assign(r.quarantinedRopes.begin(), r.quarantinedRopes.end());
  out.profile = r.profile;
  out.liveParticles = r.liveParticles;
  out.proxies = r.proxies;
  out.energy = r.energy;
  out.largestRiseStage = r.energy.largestRiseStage ? r.energy.largestRiseStage : "";
  out.energy.largestRiseStage = "";  // the string above is the one Python reads
  return out;
}

}  // namespace

void bindHybridWorld(py::module_& m) {
  py::class_<BodyDef>(m, "BodyDef",
                      "Everything that makes a body; validated by HybridWorld.create_body.")
      .def(py::init<>())
      .def_readwrite("shape", &BodyDef::shape,
                     "Shape in the body frame (origin at the centre of mass).")
      .def_readwrite("mass", &BodyDef::mass, "kg, finite, > 0.")
      .def_readwrite("material", &BodyDef::material)
      .def_readwrite("pose", &BodyDef::pose, "Centre of mass and orientation.")
      .def_readwrite("linear_velocity", &BodyDef::linearVelocity, "m/s, Bullet's convention.")
      .def_readwrite("angular_velocity", &BodyDef::angularVelocity, "rad/s, world frame.")
      .def_readwrite("cluster", &BodyDef::cluster, "How the body is sampled into particles.")
      .def_property(
          "cluster_template",
          [](const BodyDef& d) {
            return std::const_pointer_cast<bridge::ClusterTemplate>(d.clusterTemplate);
          },
          [](BodyDef& d, std::shared_ptr<bridge::ClusterTemplate> t) {
            d.clusterTemplate = std::move(t);
          },
          "A template to use instead of sampling (None: the world samples and shares one).")
      .def_readwrite("representation", &BodyDef::representation)
      .def_readwrite("policies", &BodyDef::policies);

  py::class_<HybridSettings>(m, "HybridSettings",
                             "World configuration; validated by the HybridWorld constructor.")
      .def(py::init<>())
      .def_readwrite("gravity", &HybridSettings::gravity, "m/s^2, both sides.")
      .def_readwrite("fixed_dt", &HybridSettings::fixedDt, "s, > 0: the step step() takes.")
      .def_readwrite("substeps", &HybridSettings::substeps, "Particle sub-steps per step, >= 1.")
      .def_readwrite("solver_iterations", &HybridSettings::solverIterations,
                     "Bullet sequential impulse iterations, >= 1.")
      .def_readwrite("particles", &HybridSettings::particles,
                     "Particle world settings (gravity and substeps come from above).")
      .def_readwrite("particle_budget", &HybridSettings::particleBudget, "Cap on live particles.")
      .def_readwrite("contact_slop", &HybridSettings::contactSlop, "m.")
      .def_readwrite("plane_multipoint_contacts", &HybridSettings::planeMultipointContacts)
      .def_readwrite("rigid_split_impulse", &HybridSettings::rigidSplitImpulse)
      .def_readwrite("support_mass_ratio", &HybridSettings::supportMassRatio)
      .def_readwrite("energy_ledger", &HybridSettings::energyLedger,
                     "Measure the energy ledger each step.");

  py::class_<RopeDef>(m, "RopeDef",
                      "A chain of particles joined by distance constraints, optionally pinned "
                      "two-way to rigid bodies at its ends.")
      .def(py::init<>())
      .def_property(
          "points", [](const RopeDef& r) { return toArray(r.points); },
          [](RopeDef& r, const Points& p) { r.points = toVectors(p); },
          "Particle positions, m (n x 3, n >= 2).")
      .def_readwrite("mass", &RopeDef::mass, "kg per particle, > 0.")
      .def_readwrite("radius", &RopeDef::radius, "m, > 0.")
      .def_readwrite("compliance", &RopeDef::compliance, "m/N, >= 0.")
      .def_readwrite("material", &RopeDef::material)
      .def_readwrite("start_body", &RopeDef::startBody, "Unset: free end.")
      .def_readwrite("end_body", &RopeDef::endBody)
      .def_readwrite("start_local", &RopeDef::startLocal, "Pin point in the body frame, m.")
      .def_readwrite("end_local", &RopeDef::endLocal);

  // ---- the report ----
  py::enum_<SwitchCause>(m, "SwitchCause", "Why a body changed representation.")
      .value("Request", SwitchCause::Request)
      .value("Impact", SwitchCause::Impact)
      .value("Rest", SwitchCause::Rest)
      .value("RegionOfInterest", SwitchCause::RegionOfInterest)
      .value("Budget", SwitchCause::Budget);
  py::class_<SwitchEvent>(m, "SwitchEvent",
                          "A body changed representation at the start of the step reporting it.")
      .def_readonly("body", &SwitchEvent::body)
      .def_readonly("from_", &SwitchEvent::from, "Representation before (`from` is a keyword).")
      .def_readonly("to", &SwitchEvent::to)
      .def_readonly("cause", &SwitchEvent::cause)
      .def_readonly("free_flight", &SwitchEvent::freeFlight,
                    "Velocity shifted by g dt / 2 between the two conventions.")
      .def_readonly("report", &SwitchEvent::report, "The bridge's figures for the conversion.");
  py::class_<FractureEvent>(m, "FractureEvent",
                            "A particle body broke into rigid fragments (new ids); the parent is "
                            "destroyed. Angular momenta about the world origin.")
      .def_readonly("parent", &FractureEvent::parent)
      .def_readonly("fragments", &FractureEvent::fragments)
      .def_readonly("linear_momentum_before", &FractureEvent::linearMomentumBefore)
      .def_readonly("angular_momentum_before", &FractureEvent::angularMomentumBefore)
      .def_readonly("linear_momentum_after", &FractureEvent::linearMomentumAfter)
      .def_readonly("angular_momentum_after", &FractureEvent::angularMomentumAfter);
  py::class_<StepProfile>(m, "StepProfile", "Wall-clock time of each stage of a step, ms.")
      .def_readonly("commands", &StepProfile::commands)
      .def_readonly("rigid_step", &StepProfile::rigidStep)
      .def_readonly("gather", &StepProfile::gather)
      .def_readonly("particle_step", &StepProfile::particleStep)
      .def_readonly("write_back", &StepProfile::writeBack)
      .def_readonly("policies", &StepProfile::policies)
      .def_readonly("report", &StepProfile::report)
      .def_readonly("total", &StepProfile::total);
  py::class_<EnergyLedger>(m, "EnergyLedger", R"doc(
Where a step's energy went, J: the world's total energy (kinetic + potential -m g.x + elastic)
sampled at the stage boundaries. commands + rigid_step + particle_step + write_back = end - start;
`external` is what changed between the previous step's end and this step's start.)doc")
      .def_readonly("start", &EnergyLedger::start)
      .def_readonly("external", &EnergyLedger::external)
      .def_readonly("commands", &EnergyLedger::commands)
      .def_readonly("rigid_step", &EnergyLedger::rigidStep)
      .def_readonly("particle_step", &EnergyLedger::particleStep)
      .def_readonly("write_back", &EnergyLedger::writeBack)
      .def_readonly("end", &EnergyLedger::end)
      .def_readonly("largest_rise_body", &EnergyLedger::largestRiseBody)
      .def_readonly("largest_rise", &EnergyLedger::largestRise, "J.");
  py::class_<PyStepReport>(m, "StepReport", "What a HybridWorld step reported (copies).")
      .def_readonly("switches", &PyStepReport::switches)
      .def_readonly("fractures", &PyStepReport::fractures)
      .def_readonly("quarantined", &PyStepReport::quarantined,
                    "Bodies whose state turned non-finite this step (restored and frozen).")
      .def_readonly("quarantined_ropes", &PyStepReport::quarantinedRopes)
      .def_readonly("profile", &PyStepReport::profile)
      .def_readonly("live_particles", &PyStepReport::liveParticles)
      .def_readonly("proxies", &PyStepReport::proxies)
      .def_readonly("energy", &PyStepReport::energy)
      .def_readonly("largest_rise_stage", &PyStepReport::largestRiseStage,
                    "Stage of energy.largest_rise (empty when no body rose).");

  // ---- the world ----
  using W = PyHybridWorld;
  static constexpr auto structureVersion = [](const W& w) { return w.world->structureVersion(); };
  static constexpr auto ropePositions = [](const W& w, RopeId id) {
    return w.get().ropePositions(id);
  };
  static constexpr auto bodyPositions = [](const W& w, BodyId id) {
    return w.get().particlePositions(id);
  };
  py::class_<W>(m, "HybridWorld", R"doc(
One world in which each body is a Bullet rigid body or an XPBD particle cluster, touching
both ways, switching representation at step boundaries and keeping its id. Calls that reject
their input raise chimera.Error naming the field and value, world unchanged; step() never
raises for what the simulation does (it releases the GIL; a call from another thread meanwhile
raises chimera.Error). Deterministic.)doc")
      .def(py::init([](const HybridSettings& s) {
             W w;
             w.owned = std::make_unique<HybridWorld>(s);
             w.world = w.owned.get();
             w.busy = std::make_shared<BusyFlag>();
             return w;
           }),
           py::arg("settings") = HybridSettings{}, "Raises chimera.Error on invalid settings.")
      .def_property_readonly("settings", [](const W& w) { return w.get().settings(); })
      // static geometry
      .def(
          "add_static_plane",
          [](W& w, const Vec3& n, float offset, const Material& mat) {
            return w.get().addStaticPlane(n, offset, mat);
          },
          py::arg("normal"), py::arg("offset"), py::arg("material") = Material{},
          "The half-space below normal . x = offset.")
      .def(
          "add_static_box",
          [](W& w, const Vec3& half, const Pose& p, const Material& mat) {
            return w.get().addStaticBox(half, p, mat);
          },
          py::arg("half"), py::arg("pose"), py::arg("material") = Material{},
          "A static box of half extents `half` placed at `pose`.")
      .def(
          "add_static_mesh",
          [](W& w, const Points& v, const std::vector<std::array<std::uint32_t, 3>>& t,
             const Material& mat) {
            const std::vector<Vec3> vs = toVectors(v);
            return w.get().addStaticMesh(vs, t, mat);
          },
          py::arg("vertices"), py::arg("triangles"), py::arg("material") = Material{},
          "A static triangle mesh (need not be closed; counter-clockwise side out).")
      .def(
          "remove_static", [](W& w, StaticId id) { w.get().removeStatic(id); }, py::arg("id"))
      // bodies
      .def(
          "create_body", [](W& w, const BodyDef& d) { return w.get().createBody(d); },
          py::arg("definition"),
          "Creates a body now; raises chimera.Error naming the field, world unchanged.")
      .def(
          "destroy_body", [](W& w, BodyId id) { w.get().destroyBody(id); }, py::arg("id"),
          "Destroys a body (and cancels its queued switch); ropes pinned to it lose that pin.")
      .def("contains", [](const W& w, BodyId id) { return w.get().contains(id); })
      .def(
          "bodies", [](const W& w) { return w.get().bodies(); }, "Live bodies in index order.")
      .def("body_count", [](const W& w) { return w.get().bodyCount(); })
      .def(
          "request_switch",
          [](W& w, BodyId id, Representation to) { w.get().requestSwitch(id, to); }, py::arg("id"),
          py::arg("to"),
          "Queues a change of representation, applied at the start of the next step.")
      .def(
          "set_regions_of_interest",
          [](W& w, const std::vector<Aabb>& boxes, const Points& centres,
             const std::vector<float>& radii) {
            const std::vector<Vec3> c = toVectors(centres);
            w.get().setRegionsOfInterest(boxes, c, radii);
          },
          py::arg("boxes"), py::arg("sphere_centres") = Points(0, 3),
          py::arg("sphere_radii") = std::vector<float>{},
          "Replaces the region-of-interest regions (boxes, and spheres: n x 3 centres, n radii).")
      // ropes
      .def(
          "create_rope", [](W& w, const RopeDef& d) { return w.get().createRope(d); },
          py::arg("definition"))
      .def(
          "rope_positions",
          [](py::object self, RopeId id) {
            return makeView<W>(self, id, ropePositions, structureVersion, "a rope");
          },
          py::arg("id"), "Particle positions of a rope (m), a ParticleView.")
      .def(
          "destroy_rope", [](W& w, RopeId id) { w.get().destroyRope(id); }, py::arg("id"))
      // stepping
      .def(
          "step",
          [](W& w) {
            const auto guard = w.busy->enter("HybridWorld.step");
            return copyReport(w.world->step());
          },
          py::call_guard<py::gil_scoped_release>(),
          "Advances by settings.fixed_dt through the seven stages; the GIL is released.")
      .def("last_report", [](const W& w) { return copyReport(w.get().lastReport()); })
      .def_property_readonly("step_count", [](const W& w) { return w.get().stepCount(); })
      .def_property_readonly(
          "structure_version", [](const W& w) { return w.get().structureVersion(); },
          "Advances with every creation, destruction, switch and fracture.")
      // queries
      .def("representation", [](const W& w, BodyId id) { return w.get().representation(id); })
      .def("switch_pending", [](const W& w, BodyId id) { return w.get().switchPending(id); })
      .def(
          "transform", [](const W& w, BodyId id) { return w.get().transform(id); },
          "Centre of mass and orientation of the body frame (what a renderer draws).")
      .def(
          "center_of_mass", [](const W& w, BodyId id) { return w.get().centerOfMass(id); }, "m.")
      .def(
          "linear_velocity", [](const W& w, BodyId id) { return w.get().linearVelocity(id); },
          "m/s, in the representation's convention (Rigid: Bullet's, lagging by g dt / 2).")
      .def(
          "angular_velocity", [](const W& w, BodyId id) { return w.get().angularVelocity(id); },
          "rad/s, world frame.")
      .def(
          "mass", [](const W& w, BodyId id) { return w.get().mass(id); }, "kg.")
      .def(
          "linear_momentum", [](const W& w, BodyId id) { return w.get().linearMomentum(id); },
          "kg m/s.")
      .def(
          "angular_momentum", [](const W& w, BodyId id) { return w.get().angularMomentum(id); },
          "kg m^2/s about the centre of mass, world frame.")
      .def(
          "kinetic_energy", [](const W& w, BodyId id) { return w.get().kineticEnergy(id); },
          "J (Particles: including vibration and deformation).")
      .def("bounds", [](const W& w, BodyId id) { return w.get().bounds(id); })
      .def("cluster_template",
           [](const W& w, BodyId id) {
             return std::const_pointer_cast<bridge::ClusterTemplate>(w.get().clusterTemplate(id));
           })
      .def(
          "particle_group", [](const W& w, BodyId id) { return w.get().particleGroup(id); },
          "The particle group of a body in Particles (an unset handle in Rigid).")
      .def(
          "particle_positions",
          [](py::object self, BodyId id) {
            return makeView<W>(self, id, bodyPositions, structureVersion, "a body");
          },
          py::arg("id"),
          "Particle positions (m) of a body, a ParticleView (empty while Rigid); it raises "
          "chimera.Error after any structural change.")
      // actions
      .def(
          "apply_impulse",
          [](W& w, BodyId id, const Vec3& j, const Vec3& at) { w.get().applyImpulse(id, j, at); },
          py::arg("id"), py::arg("impulse"), py::arg("world_point"),
          "Adds an impulse (N s) at a world point, now.")
      .def(
          "apply_force",
          [](W& w, BodyId id, const Vec3& f, const Vec3& at) { w.get().applyForce(id, f, at); },
          py::arg("id"), py::arg("force"), py::arg("world_point"),
          "Adds a force (N) at a world point for the next step only.")
      .def(
          "set_velocity",
          [](W& w, BodyId id, const Vec3& v, const Vec3& omega) {
            w.get().setVelocity(id, v, omega);
          },
          py::arg("id"), py::arg("linear"), py::arg("angular"),
          "Sets the velocities (Rigid: Bullet's convention), keeping the pose.")
      .def(
          "state_hash", [](const W& w) { return w.get().stateHash(); },
          "FNV-1a hash of every body's and particle's state: equal = bit-identical.");
}

}  // namespace chimera::python
