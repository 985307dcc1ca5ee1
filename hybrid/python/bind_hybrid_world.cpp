// HybridWorld: settings, body, rope and joint definitions, the world's calls, spatial queries,
// and its step report (switch, fracture and contact events, profile, energy ledger) as copies
// that outlive the step.
#include "bindings.h"

#include <pybind11/functional.h>  // QueryFilter.accept: a Python callable

#include <string_view>

namespace chimera::python {
namespace {

// HybridStepReport with its spans copied (they die with the next step).
struct PyStepReport {
  std::vector<SwitchEvent> switches;
  std::vector<ContactEvent> contacts;
  std::vector<FractureEvent> fractures;
  std::vector<BodyId> quarantined;
  std::vector<RopeId> quarantinedRopes;
  StepProfile profile;
  std::uint32_t liveParticles = 0, proxies = 0;
  EnergyLedger energy;
  std::string largestRiseStage;
  DebrisReport debris;
  std::uint32_t deferredFractures = 0, deferredSwitches = 0;
};

PyStepReport copyReport(const HybridStepReport& r) {
  PyStepReport out;
  out.switches.assign(r.switches.begin(), r.switches.end());
  out.contacts.assign(r.contacts.begin(), r.contacts.end());
  out.fractures.assign(r.fractures.begin(), r.fractures.end());
  out.quarantined.assign(r.quarantined.begin(), r.quarantined.end());
  out.quarantinedRopes.assign(r.quarantinedRopes.begin(), r.quarantinedRopes.end());
  out.profile = r.profile;
  out.liveParticles = r.liveParticles;
  out.proxies = r.proxies;
  out.energy = r.energy;
  out.largestRiseStage = r.energy.largestRiseStage ? r.energy.largestRiseStage : "";
  out.energy.largestRiseStage = "";  // the string above is the one Python reads
  out.debris = r.debris;
  out.deferredFractures = r.deferredFractures;
  out.deferredSwitches = r.deferredSwitches;
  return out;
}

}  // namespace

void bindHybridWorld(py::module_& m) {
  py::class_<CollisionFilter>(m, "CollisionFilter",
                              "32 layer bits and 32 mask bits: two things collide iff "
                              "(a.layer & b.mask) and (b.layer & a.mask) are both non-zero.")
      .def(py::init([](std::uint32_t layer, std::uint32_t mask) {
             return CollisionFilter{layer, mask};
           }),
           py::arg("layer") = 1u, py::arg("mask") = ~0u)
      .def_readwrite("layer", &CollisionFilter::layer)
      .def_readwrite("mask", &CollisionFilter::mask);
  py::enum_<Motion>(m, "Motion", "How a body moves.")
      .value("Dynamic", Motion::Dynamic, "Moved by forces and contacts.")
      .value("Kinematic", Motion::Kinematic,
             "Moved only by HybridWorld.set_kinematic_target; pushes, is never pushed, stays "
             "Rigid.");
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
      .def_readwrite("policies", &BodyDef::policies)
      .def_readwrite("ccd", &BodyDef::ccd,
                     "Continuous collision detection always (settings.ccd_motion).")
      .def_readwrite("filter", &BodyDef::filter, "Collision layer and mask.")
      .def_readwrite("motion", &BodyDef::motion)
      .def_readwrite("sensor", &BodyDef::sensor,
                     "Overlaps reported as contact events, no contact response.");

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
                     "Measure the energy ledger each step.")
      .def_readwrite("ccd_motion", &HybridSettings::ccdMotion,
                     "m: a CCD body moving more than this in a step is swept.")
      .def_readwrite("auto_ccd", &HybridSettings::autoCcd,
                     "Sweep any body moving more than half its smallest extent in a step, and meet "
                     "bounces on static planes at their time of impact.")
      .def_readwrite("contact_events", &HybridSettings::contactEvents,
                     "Report contact events in each step's report.")
      .def_readwrite("max_fractures_per_step", &HybridSettings::maxFracturesPerStep,
                     "Fractures applied per step at most (0: unlimited); the rest wait, in order.")
      .def_readwrite("max_switches_per_step", &HybridSettings::maxSwitchesPerStep,
                     "Switches applied per step at most (0: unlimited); the rest wait, in order.");

  // ---- joints ----
  py::enum_<JointKind>(m, "JointKind", "What a joint holds.")
      .value("Fixed", JointKind::Fixed, "The relative pose.")
      .value("Ball", JointKind::Ball, "The anchor point (ball and socket).")
      .value("Hinge", JointKind::Hinge, "The anchor point and the axis, optionally limited.");
  py::class_<JointDef>(m, "JointDef",
                       "A joint between body_a and body_b (unset: the world); validated by "
                       "HybridWorld.add_joint. Survives switches of either body.")
      .def(py::init<>())
      .def_readwrite("kind", &JointDef::kind)
      .def_readwrite("body_a", &JointDef::bodyA, "Required.")
      .def_readwrite("body_b", &JointDef::bodyB, "Unset: the world.")
      .def_readwrite("anchor_a", &JointDef::anchorA, "The joint point in A's body frame, m.")
      .def_readwrite("anchor_b", &JointDef::anchorB,
                     "The joint point in B's body frame (world coordinates for the world), m.")
      .def_readwrite("axis", &JointDef::axis, "Hinge axis in A's body frame.")
      .def_readwrite("limited", &JointDef::limited, "Hinge: limit the angle to [lower, upper].")
      .def_readwrite("lower", &JointDef::lower, "rad, in [-pi, pi].")
      .def_readwrite("upper", &JointDef::upper, "rad, in [-pi, pi], >= lower.");
  py::class_<JointState>(m, "JointState", "A joint's anchors, axes and angles now.")
      .def_readonly("anchor_a", &JointState::anchorA, "A's anchor, world, m.")
      .def_readonly("anchor_b", &JointState::anchorB, "B's (or the world) anchor, world, m.")
      .def_readonly("axis_a", &JointState::axisA, "Hinge axis as A carries it, world.")
      .def_readonly("axis_b", &JointState::axisB, "Hinge axis as B carries it, world.")
      .def_readonly("hinge_angle", &JointState::hingeAngle, "rad.")
      .def_readonly("angle_error", &JointState::angleError, "Fixed: rad.")
      .def_readonly("bullet", &JointState::bullet,
                    "True while a Bullet constraint, False while a particle-world joint.");

  // ---- spatial queries ----
  py::class_<QueryTarget>(m, "QueryTarget", "A body or a piece of static geometry a query found.")
      .def_readonly("body", &QueryTarget::body, "Unset for static geometry.")
      .def_readonly("static_geometry", &QueryTarget::staticGeometry, "Unset for a body.")
      .def_readonly("representation", &QueryTarget::representation);
  py::class_<QueryHit>(m, "QueryHit", "A hit of a ray or a swept shape.")
      .def_readonly("target", &QueryHit::target)
      .def_readonly("point", &QueryHit::point, "World point of first contact, m.")
      .def_readonly("normal", &QueryHit::normal, "Unit normal out of the target.")
      .def_readonly("fraction", &QueryHit::fraction,
                    "In [0, 1]: the hit is at start + fraction * translation.");
  py::class_<QueryFilter>(m, "QueryFilter", "Which targets a query considers.")
      .def(py::init<>())
      .def_readwrite("bodies", &QueryFilter::bodies)
      .def_readwrite("statics", &QueryFilter::statics)
      .def_readwrite("mask", &QueryFilter::mask, "Layers considered.")
      .def_readwrite("accept", &QueryFilter::accept,
                     "Optional callable(QueryTarget) -> bool; False skips the candidate.");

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
      .def_readonly("angular_momentum_after", &FractureEvent::angularMomentumAfter,
                    "Sum over fragments and debris, about the origin.")
      .def_readonly("debris_pieces", &FractureEvent::debrisPieces,
                    "Pieces kept as debris particles (ClusterSettings.small_fragments).")
      .def_readonly("debris_particles", &FractureEvent::debrisParticles)
      .def_readonly("debris_mass", &FractureEvent::debrisMass, "kg.");
  py::class_<DebrisReport>(m, "DebrisReport",
                           "Debris alive after the step and removed in it (after its lifetime).")
      .def_readonly("live_pieces", &DebrisReport::livePieces)
      .def_readonly("live_particles", &DebrisReport::liveParticles)
      .def_readonly("removed_pieces", &DebrisReport::removedPieces)
      .def_readonly("removed_particles", &DebrisReport::removedParticles)
      .def_readonly("removed_mass", &DebrisReport::removedMass, "kg.")
      .def_readonly("removed_linear_momentum", &DebrisReport::removedLinearMomentum, "kg m/s.")
      .def_readonly("removed_angular_momentum", &DebrisReport::removedAngularMomentum,
                    "kg m^2/s about the origin.")
      .def_readonly("removed_energy", &DebrisReport::removedEnergy,
                    "J, part of the ledger's commands entry.");
  py::enum_<ContactPhase>(m, "ContactPhase", "Where a contact is in its life.")
      .value("Begin", ContactPhase::Begin, "Touching this step, not in the previous one.")
      .value("Persist", ContactPhase::Persist, "Touching this step and the previous one.")
      .value("End", ContactPhase::End, "Touching in the previous step, not in this one.");
  py::class_<ContactEvent>(m, "ContactEvent",
                           "A pair of bodies, or a body and static geometry, that touched; "
                           "keyed by body, so a switch neither ends nor begins it.")
      .def_readonly("phase", &ContactEvent::phase)
      .def_readonly("a", &ContactEvent::a, "The body of the lower index.")
      .def_readonly("b", &ContactEvent::b, "The other body; unset for static geometry.")
      .def_readonly("static_id", &ContactEvent::staticId, "The static geometry a touched.")
      .def_readonly("rep_a", &ContactEvent::repA)
      .def_readonly("rep_b", &ContactEvent::repB)
      .def_readonly("normal_impulse", &ContactEvent::normalImpulse,
                    "Total normal impulse of the step, N s.")
      .def_readonly("impulse", &ContactEvent::impulse,
                    "The whole contact impulse on a (normal and friction), N s.")
      .def_readonly("depth", &ContactEvent::depth, "Deepest penetration this step, m.")
      .def_readonly("point", &ContactEvent::point, "The deepest contact's point, m.")
      .def_readonly("normal", &ContactEvent::normal, "Its unit normal, from b into a.")
      .def_readonly("contacts", &ContactEvent::contacts, "Contact points of the pair.")
      .def_readonly("sensor", &ContactEvent::sensor, "One side is a sensor.");
  py::class_<StepProfile>(m, "StepProfile", "Wall-clock time of each stage of a step, ms.")
      .def_readonly("commands", &StepProfile::commands)
      .def_readonly("rigid_step", &StepProfile::rigidStep)
      .def_readonly("gather", &StepProfile::gather)
      .def_readonly("particle_step", &StepProfile::particleStep)
      .def_readonly("write_back", &StepProfile::writeBack)
      .def_readonly("policies", &StepProfile::policies)
      .def_readonly("report", &StepProfile::report)
      .def_readonly("ledger", &StepProfile::ledger)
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
      .def_readonly("contacts", &PyStepReport::contacts,
                    "Contact events, by body index (HybridSettings.contact_events).")
      .def_readonly("fractures", &PyStepReport::fractures)
      .def_readonly("quarantined", &PyStepReport::quarantined,
                    "Bodies whose state turned non-finite this step (restored and frozen).")
      .def_readonly("quarantined_ropes", &PyStepReport::quarantinedRopes)
      .def_readonly("profile", &PyStepReport::profile)
      .def_readonly("live_particles", &PyStepReport::liveParticles)
      .def_readonly("proxies", &PyStepReport::proxies)
      .def_readonly("energy", &PyStepReport::energy)
      .def_readonly("largest_rise_stage", &PyStepReport::largestRiseStage,
                    "Stage of energy.largest_rise (empty when no body rose).")
      .def_readonly("debris", &PyStepReport::debris)
      .def_readonly("deferred_fractures", &PyStepReport::deferredFractures,
                    "Fractures left queued by HybridSettings.max_fractures_per_step.")
      .def_readonly("deferred_switches", &PyStepReport::deferredSwitches,
                    "Switches left queued by HybridSettings.max_switches_per_step.");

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
          [](W& w, const Vec3& n, float offset, const Material& mat, const CollisionFilter& f,
             bool sensor) { return w.get().addStaticPlane(n, offset, mat, f, sensor); },
          py::arg("normal"), py::arg("offset"), py::arg("material") = Material{},
          py::arg("filter") = CollisionFilter{}, py::arg("sensor") = false,
          "The half-space below normal . x = offset.")
      .def(
          "add_static_box",
          [](W& w, const Vec3& half, const Pose& p, const Material& mat, const CollisionFilter& f,
             bool sensor) { return w.get().addStaticBox(half, p, mat, f, sensor); },
          py::arg("half"), py::arg("pose"), py::arg("material") = Material{},
          py::arg("filter") = CollisionFilter{}, py::arg("sensor") = false,
          "A static box of half extents `half` placed at `pose`.")
      .def(
          "add_static_mesh",
          [](W& w, const Points& v, const std::vector<std::array<std::uint32_t, 3>>& t,
             const Material& mat, const CollisionFilter& f, bool sensor) {
            const std::vector<Vec3> vs = toVectors(v);
            return w.get().addStaticMesh(vs, t, mat, f, sensor);
          },
          py::arg("vertices"), py::arg("triangles"), py::arg("material") = Material{},
          py::arg("filter") = CollisionFilter{}, py::arg("sensor") = false,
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
          "set_kinematic_target",
          [](W& w, BodyId id, const Pose& p) { w.get().setKinematicTarget(id, p); }, py::arg("id"),
          py::arg("pose"),
          "Moves a kinematic body to `pose` over the next step (velocity from the motion).")
      .def(
          "ignore_collision",
          [](W& w, BodyId a, BodyId b, bool ignore) { w.get().ignoreCollision(a, b, ignore); },
          py::arg("a"), py::arg("b"), py::arg("ignore") = true,
          "Stops (or restores) contacts between two bodies, in both representations.")
      .def("collision_ignored",
           [](const W& w, BodyId a, BodyId b) { return w.get().collisionIgnored(a, b); })
      // joints
      .def(
          "add_joint", [](W& w, const JointDef& d) { return w.get().addJoint(d); },
          py::arg("definition"),
          "Adds a joint (Bullet constraint while its bodies are rigid, particle-world joint "
          "once any is particles); raises chimera.Error on bad input, world unchanged.")
      .def(
          "remove_joint", [](W& w, JointId id) { w.get().removeJoint(id); }, py::arg("id"))
      .def("contains_joint", [](const W& w, JointId id) { return w.get().contains(id); })
      .def(
          "joints", [](const W& w) { return w.get().joints(); }, "Live joints in index order.")
      .def(
          "joint_state", [](const W& w, JointId id) { return w.get().jointState(id); },
          py::arg("id"))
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
      // spatial queries
      .def(
          "ray_cast",
          [](const W& w, const Vec3& o, const Vec3& t, const QueryFilter& f) {
            return w.get().rayCast(o, t, f);
          },
          py::arg("origin"), py::arg("translation"), py::arg("filter") = QueryFilter{},
          "The closest hit of the segment origin -> origin + translation, or None.")
      .def(
          "ray_cast_all",
          [](const W& w, const Vec3& o, const Vec3& t, const QueryFilter& f) {
            return w.get().rayCastAll(o, t, f);
          },
          py::arg("origin"), py::arg("translation"), py::arg("filter") = QueryFilter{},
          "Every hit of the segment (one per target), by fraction.")
      .def(
          "sphere_cast",
          [](const W& w, const Vec3& c, float r, const Vec3& t, const QueryFilter& f) {
            return w.get().sphereCast(c, r, t, f);
          },
          py::arg("centre"), py::arg("radius"), py::arg("translation"),
          py::arg("filter") = QueryFilter{}, "The first hit of a swept sphere, or None.")
      .def(
          "shape_cast",
          [](const W& w, const bridge::ShapeDesc& s, const Pose& p, const Vec3& t,
             const QueryFilter& f) { return w.get().shapeCast(s, p, t, f); },
          py::arg("shape"), py::arg("start"), py::arg("translation"),
          py::arg("filter") = QueryFilter{},
          "The first hit of a box, sphere or capsule swept without rotation, or None.")
      .def(
          "overlap",
          [](const W& w, const bridge::ShapeDesc& s, const Pose& p, const QueryFilter& f) {
            return w.get().overlap(s, p, f);
          },
          py::arg("shape"), py::arg("pose"), py::arg("filter") = QueryFilter{},
          "Every target a box, sphere or capsule at `pose` overlaps.")
      .def(
          "overlap_aabb",
          [](const W& w, const Aabb& box, const QueryFilter& f) {
            return w.get().overlapAabb(box, f);
          },
          py::arg("box"), py::arg("filter") = QueryFilter{},
          "Every target the axis-aligned box overlaps.")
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
          "FNV-1a hash of every body's and particle's state: equal = bit-identical.")
      // snapshots
      .def(
          "save_snapshot",
          [](const W& w) {
            const std::vector<std::uint8_t> b = w.get().saveSnapshot();
            return py::bytes(reinterpret_cast<const char*>(b.data()), b.size());
          },
          "The whole world as bytes (versioned, sectioned, CRC-32): bodies in either "
          "representation, ids, queued switches, ropes, joints, settings.")
      .def(
          "restore_snapshot",
          [](W& w, const py::bytes& snapshot) {
            const std::string_view s = snapshot;
            w.get().restoreSnapshot(
                std::span(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()));
          },
          py::arg("snapshot"),
          "Replaces the world by a snapshot's; raises chimera.Error naming the section and "
          "field of a corrupt or truncated one, world unchanged. Particle views turn stale.");
}

}  // namespace chimera::python
