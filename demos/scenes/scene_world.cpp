// SceneWorld: builds a Scene into a HybridWorld for one mode and measures it.
#include "scene_world.h"

#include <btBulletDynamicsCommon.h>
#include <chimera/bridge/bullet_translation.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace chimera::scenes {

const char* toString(Mode m) {
  switch (m) {
    case Mode::Rigid:
      return "rigid";
    case Mode::Particles:
      return "particles";
    case Mode::Hybrid:
      return "hybrid";
  }
  return "?";
}

namespace {

HybridSettings settingsFor(const Scene& scene) {
  return scene.settings;
}

// Support of the shape's collision surface along the body-frame direction d (unit): max d . x.
float support(const bridge::ShapeDesc& s, const Vec3& d) {
  using bridge::ShapeType;
  switch (s.type) {
    case ShapeType::Box:
      return s.halfExtents.cwiseProduct(d).cwiseAbs().sum();
    case ShapeType::Sphere:
      return s.radius;
    case ShapeType::Capsule:
      return s.halfHeight * std::abs(d[s.axis]) + s.radius;
    case ShapeType::Cylinder: {
      const float a = std::abs(d[s.axis]);
      return s.halfHeight * a + s.radius * std::sqrt(std::max(0.0f, 1.0f - a * a));
    }
    case ShapeType::Cone: {
      const float a = d[s.axis];
      const float side = std::sqrt(std::max(0.0f, 1.0f - a * a));
      return std::max(s.halfHeight * a, -s.halfHeight * a + s.radius * side) + s.margin;
    }
    case ShapeType::ConvexHull:
    case ShapeType::TriangleMesh: {
      float best = -std::numeric_limits<float>::infinity();
      for (const Vec3& p : s.points) best = std::max(best, p.dot(d));
      return best + (s.type == ShapeType::ConvexHull ? s.margin : 0.0f);
    }
    case ShapeType::Compound: {
      float best = -std::numeric_limits<float>::infinity();
      for (const bridge::ShapeChild& c : s.children) {
        const Vec3 local = c.pose.orientation.conjugate() * d;
        best = std::max(best, c.pose.position.dot(d) + support(c.shape, local));
      }
      return best;
    }
  }
  return 0.0f;
}

}  // namespace

float lowestAlong(const bridge::ShapeDesc& s, const Pose& pose, const Vec3& n) {
  const Vec3 local = pose.orientation.conjugate() * (-n);
  return n.dot(pose.position) - support(s, local);
}

SceneWorld::SceneWorld(const Scene& scene, Mode mode)
    : scene_(scene), mode_(mode), world_(settingsFor(scene)) {
  for (std::size_t i = 0; i < scene_.statics.size(); ++i) {
    const StaticDesc& s = scene_.statics[i];
    try {
      if (s.type == StaticDesc::Type::Plane)
        world_.addStaticPlane(s.normal, s.offset, s.material);
      else
        world_.addStaticBox(s.halfExtents, s.pose, s.material);
    } catch (const Error& e) {
      throw Error("statics[" + std::to_string(i) + "]: " + e.what());
    }
  }
  // Bodies a rope hangs from stay rigid in every mode.
  std::vector<std::string> pinned;
  for (const RopeDesc& r : scene_.ropes) {
    if (!r.startBody.empty()) pinned.push_back(r.startBody);
    if (!r.endBody.empty()) pinned.push_back(r.endBody);
  }
  std::vector<std::pair<std::string, BodyId>> named;
  for (std::size_t i = 0; i < scene_.bodies.size(); ++i) {
    const BodyDesc& b = scene_.bodies[i];
    BodyDef def = b.def;
    const bool isPinned = std::find(pinned.begin(), pinned.end(), b.name) != pinned.end();
    if (mode_ != Mode::Hybrid) {
      def.policies = Policies{};
      def.representation =
          mode_ == Mode::Rigid || isPinned ? Representation::Rigid : Representation::Particles;
    } else if (isPinned) {
      def.representation = Representation::Rigid;
    }
    for (int z = 0; z < b.gridCount[2]; ++z)
      for (int y = 0; y < b.gridCount[1]; ++y)
        for (int x = 0; x < b.gridCount[0]; ++x) {
          BodyDef copy = def;
          copy.pose.position += Vec3(b.gridSpacing.x() * float(x) + (y % 2 ? b.rowOffset : 0.0f),
                                     b.gridSpacing.y() * float(y), b.gridSpacing.z() * float(z));
          BodyId id;
          try {
            id = world_.createBody(copy);
          } catch (const Error& e) {
            throw Error("bodies[" + std::to_string(i) + "] (" + b.name + "): " + e.what());
          }
          if (colors_.size() <= id.index) colors_.resize(id.index + 1);
          colors_[id.index] = b.color;
          named.emplace_back(b.name, id);
        }
  }
  auto find = [&](const std::string& name) {
    for (const auto& [n, id] : named)
      if (n == name) return id;
    return BodyId{};
  };
  for (std::size_t i = 0; i < scene_.ropes.size(); ++i) {
    const RopeDesc& r = scene_.ropes[i];
    RopeDef def;
    for (int k = 0; k <= r.segments; ++k)
      def.points.push_back(r.from + (r.to - r.from) * (float(k) / float(r.segments)));
    def.mass = r.mass;
    def.radius = r.radius;
    def.compliance = r.compliance;
    def.material = r.material;
    try {
      if (!r.startBody.empty()) {
        def.startBody = find(r.startBody);
        const Pose p = world_.transform(def.startBody);
        def.startLocal = p.orientation.conjugate() * (r.from - p.position);
      }
      if (!r.endBody.empty()) {
        def.endBody = find(r.endBody);
        const Pose p = world_.transform(def.endBody);
        def.endLocal = p.orientation.conjugate() * (r.to - p.position);
      }
      ropes_.push_back(world_.createRope(def));
    } catch (const Error& e) {
      throw Error("ropes[" + std::to_string(i) + "]: " + e.what());
    }
  }
  updateRegion();
}

double SceneWorld::time() const {
  return double(world_.stepCount()) * double(world_.settings().fixedDt);
}

Vec3 SceneWorld::regionCentre() const {
  if (!scene_.region) return Vec3::Zero();
  const float u = std::clamp(float(time() / double(scene_.seconds)), 0.0f, 1.0f);
  return scene_.region->from + (scene_.region->to - scene_.region->from) * u;
}

void SceneWorld::updateRegion() {
  if (!scene_.region || mode_ != Mode::Hybrid) return;
  const Vec3 c = regionCentre();
  const float r = scene_.region->radius;
  world_.setRegionsOfInterest({}, std::span(&c, 1), std::span(&r, 1));
}

const HybridStepReport& SceneWorld::step() {
  updateRegion();
  const HybridStepReport& rep = world_.step();
  for (const FractureEvent& f : rep.fractures) {
    const std::array<float, 3> c =
        f.parent.index < colors_.size() ? colors_[f.parent.index] : std::array{0.7f, 0.7f, 0.7f};
    for (BodyId id : f.fragments) {
      if (colors_.size() <= id.index) colors_.resize(id.index + 1);
      colors_[id.index] = c;
    }
  }
  return rep;
}

std::array<float, 3> SceneWorld::color(BodyId id) const {
  if (id.index < colors_.size()) return colors_[id.index];
  return {0.7f, 0.7f, 0.7f};
}

const bridge::ShapeDesc& SceneWorld::shape(BodyId id) const {
  if (const auto t = world_.clusterTemplate(id)) return t->shape;
  if (shapes_.size() <= id.index) shapes_.resize(id.index + 1);
  CachedShape& c = shapes_[id.index];
  if (c.generation != id.generation) {
    // bulletBody is not const (an escape hatch); reading its shape changes nothing.
    btRigidBody* body = const_cast<HybridWorld&>(world_).bulletBody(id);
    c.shape = bridge::shapeFromBullet(*body->getCollisionShape());
    c.generation = id.generation;
  }
  return c.shape;
}

Measures SceneWorld::measure() const {
  Measures m;
  const Eigen::Vector3d g = world_.settings().gravity.cast<double>();
  const pbd::ParticleWorld& pw = world_.particleWorld();
  std::vector<pbd::GroupHandle> bodyGroups;
  auto planeDepth = [&](float offset, float lowest) {
    m.penetration = std::max(m.penetration, double(offset - lowest));
  };
  for (BodyId id : world_.bodies()) {
    ++m.bodies;
    const double mass = world_.mass(id);
    const Eigen::Vector3d c = world_.centerOfMass(id).cast<double>();
    const Eigen::Vector3d p = world_.linearMomentum(id).cast<double>();
    m.kinetic += world_.kineticEnergy(id);
    m.potential -= mass * g.dot(c);
    m.momentum += p;
    m.angularMomentum += world_.angularMomentum(id).cast<double>() + c.cross(p);
    const pbd::GroupHandle gh = world_.particleGroup(id);
    if (gh.isSet()) {
      ++m.particleBodies;
      bodyGroups.push_back(gh);
    } else {
      ++m.rigidBodies;
      const Pose pose = world_.transform(id);
      const bridge::ShapeDesc& bodyShape = shape(id);
      for (const StaticDesc& s : scene_.statics)
        if (s.type == StaticDesc::Type::Plane)
          planeDepth(s.offset, lowestAlong(bodyShape, pose, s.normal));
    }
  }
  for (pbd::GroupHandle gh : pw.groups()) {
    const auto x = pw.positions(gh);
    const auto r = pw.radii(gh);
    for (const StaticDesc& s : scene_.statics)
      if (s.type == StaticDesc::Type::Plane)
        for (std::size_t i = 0; i < x.size(); ++i) planeDepth(s.offset, s.normal.dot(x[i]) - r[i]);
    if (std::find(bodyGroups.begin(), bodyGroups.end(), gh) != bodyGroups.end()) continue;
    // A rope: not a body, so its totals come from the particle world.
    const auto mass = pw.masses(gh);
    for (std::size_t i = 0; i < x.size(); ++i)
      m.potential -= double(mass[i]) * g.dot(x[i].cast<double>());
    m.kinetic += pw.kineticEnergy(gh);
    m.momentum += pw.linearMomentum(gh).cast<double>();
    m.angularMomentum += pw.angularMomentum(gh, Vec3::Zero()).cast<double>();
  }
  m.particles = pw.particleCount();
  return m;
}

}  // namespace chimera::scenes
