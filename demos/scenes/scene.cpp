// Scene loading: JSON -> Scene, every field checked, nothing returned until all of it is valid.
//
// Each object is read through a Reader that knows its path ("bodies[2].shape.half") and the
// keys it accepts: a misspelt key is an error, not a silently ignored field. Values are checked
// here for what the file format promises (types, ranges, names); then the scene is built once
// in every mode in scratch worlds, so anything HybridWorld would refuse (a shape that cannot
// be sampled, say) is found at load time too, with the body's index and name.
#include "scene.h"

#include "scene_world.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <sstream>

#ifndef CHIMERA_SCENES_SOURCE_DIR
#define CHIMERA_SCENES_SOURCE_DIR "."
#endif

namespace chimera::scenes {
namespace {

using nlohmann::json;

// The reason a field is refused; turned into "<source>: <path>: <reason>" by parseScene.
struct FieldError {
  std::string path, reason;
};

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
  throw FieldError{path, reason};
}

std::string show(float v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

class Reader {
 public:
  Reader(const json& j, std::string path, std::initializer_list<const char*> allowed)
      : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) fail(path_.empty() ? "(top level)" : path_, "must be an object");
    for (const auto& [key, value] : j_.items()) {
      (void)value;
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; })) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(at(key), "unknown field (expected one of: " + list + ")");
      }
    }
  }

  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const char* key) const { return j_.contains(key); }
  const json& raw(const char* key) const {
    if (!has(key)) fail(at(key), "missing required field");
    return j_.at(key);
  }

  float number(const char* key, std::optional<float> fallback = std::nullopt) const {
    if (!has(key)) {
      if (!fallback) fail(at(key), "missing required field");
      return *fallback;
    }
    const json& v = j_.at(key);
    if (!v.is_number()) fail(at(key), "must be a number, got " + std::string(v.type_name()));
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::abs(d) > 1e30) fail(at(key), "must be finite");
    return float(d);
  }
  float positive(const char* key, std::optional<float> fallback = std::nullopt) const {
    const float v = number(key, fallback);
    if (!(v > 0.0f)) fail(at(key), "must be > 0, got " + show(v));
    return v;
  }
  float nonNegative(const char* key, std::optional<float> fallback = std::nullopt) const {
    const float v = number(key, fallback);
    if (!(v >= 0.0f)) fail(at(key), "must be >= 0, got " + show(v));
    return v;
  }
  float unit(const char* key, float fallback) const {
    const float v = number(key, fallback);
    if (v < 0.0f || v > 1.0f) fail(at(key), "must be in [0, 1], got " + show(v));
    return v;
  }
  int integer(const char* key, int fallback, int lo, int hi) const {
    if (!has(key)) return fallback;
    const json& v = j_.at(key);
    if (!v.is_number_integer()) fail(at(key), "must be an integer");
    const long long i = v.get<long long>();
    if (i < lo || i > hi)
      fail(at(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                        std::to_string(i));
    return int(i);
  }
  bool boolean(const char* key, bool fallback) const {
    if (!has(key)) return fallback;
    if (!j_.at(key).is_boolean()) fail(at(key), "must be true or false");
    return j_.at(key).get<bool>();
  }
  std::string string(const char* key, std::optional<std::string> fallback = std::nullopt) const {
    if (!has(key)) {
      if (!fallback) fail(at(key), "missing required field");
      return *fallback;
    }
    if (!j_.at(key).is_string()) fail(at(key), "must be a string");
    return j_.at(key).get<std::string>();
  }
  Vec3 vec3(const char* key, std::optional<Vec3> fallback = std::nullopt) const {
    if (!has(key)) {
      if (!fallback) fail(at(key), "missing required field");
      return *fallback;
    }
    const json& v = j_.at(key);
    if (!v.is_array() || v.size() != 3) fail(at(key), "must be an array of 3 numbers");
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number()) fail(at(key), "must be an array of 3 numbers");
      const double d = v[i].get<double>();
      if (!std::isfinite(d) || std::abs(d) > 1e30) fail(at(key), "must be finite");
      r[i] = float(d);
    }
    return r;
  }
  Vec3 positiveVec3(const char* key, std::optional<Vec3> fallback = std::nullopt) const {
    const Vec3 v = vec3(key, fallback);
    if (!(v.array() > 0.0f).all()) fail(at(key), "every component must be > 0");
    return v;
  }
  template <class T>
  T choice(const char* key, T fallback,
           std::initializer_list<std::pair<const char*, T>> options) const {
    if (!has(key)) return fallback;
    const std::string s = string(key);
    std::string list;
    for (const auto& [name, value] : options) {
      if (s == name) return value;
      list += std::string(list.empty() ? "" : ", ") + name;
    }
    fail(at(key), "unknown value \"" + s + "\" (expected one of: " + list + ")");
  }

 private:
  const json& j_;
  std::string path_;
};

Quat readRotation(const Reader& r, const char* key) {
  if (!r.has(key)) return Quat::Identity();
  const Reader q(r.raw(key), r.at(key), {"axis", "degrees"});
  const Vec3 axis = q.vec3("axis");
  if (axis.norm() < 1e-6f) fail(q.at("axis"), "must not be zero");
  const float deg = q.number("degrees");
  return Quat(Eigen::AngleAxisf(deg * std::numbers::pi_v<float> / 180.0f, axis.normalized()));
}

Material readMaterial(const Reader& r, const char* key) {
  Material m;
  if (!r.has(key)) return m;
  const Reader q(r.raw(key), r.at(key), {"friction", "restitution"});
  m.friction = q.nonNegative("friction", m.friction);
  m.restitution = q.unit("restitution", m.restitution);
  return m;
}

int readAxis(const Reader& r) {
  return r.choice<int>("axis", 1, {{"x", 0}, {"y", 1}, {"z", 2}});
}

bridge::ShapeDesc readShape(const Reader& parent, const char* key) {
  const Reader r(parent.raw(key), parent.at(key), {"type", "half", "radius", "halfHeight", "axis"});
  const std::string type = r.string("type");
  if (type == "box") return bridge::ShapeDesc::box(r.positiveVec3("half"));
  if (type == "sphere") return bridge::ShapeDesc::sphere(r.positive("radius"));
  if (type == "capsule")
    return bridge::ShapeDesc::capsule(r.positive("radius"), r.nonNegative("halfHeight"),
                                      readAxis(r));
  if (type == "cylinder")
    return bridge::ShapeDesc::cylinder(r.positive("radius"), r.positive("halfHeight"), readAxis(r));
  if (type == "cone")
    return bridge::ShapeDesc::cone(r.positive("radius"), r.positive("halfHeight"), readAxis(r));
  fail(r.at("type"),
       "unknown shape \"" + type + "\" (expected one of: box, sphere, capsule, cylinder, cone)");
}

bridge::ClusterSettings readCluster(const Reader& parent) {
  bridge::ClusterSettings c;
  if (!parent.has("cluster")) return c;
  const Reader r(parent.raw("cluster"), parent.at("cluster"),
                 {"radius", "model", "stiffness", "diagonalLinks", "compliance", "breakable",
                  "breakForce", "breakStrain"});
  c.particleRadius = r.positive("radius", c.particleRadius);
  c.model =
      r.choice<bridge::ClusterModel>("model", c.model,
                                     {{"shapeMatching", bridge::ClusterModel::ShapeMatching},
                                      {"distanceNetwork", bridge::ClusterModel::DistanceNetwork},
                                      {"both", bridge::ClusterModel::Both}});
  c.shapeMatchStiffness = r.positive("stiffness", c.shapeMatchStiffness);
  if (c.shapeMatchStiffness > 1.0f) fail(r.at("stiffness"), "must be in (0, 1]");
  c.diagonalLinks = r.boolean("diagonalLinks", c.diagonalLinks);
  c.linkCompliance = r.nonNegative("compliance", c.linkCompliance);
  c.breakable = r.boolean("breakable", c.breakable);
  if (r.has("breakForce")) c.breakForce = r.positive("breakForce");
  if (r.has("breakStrain")) c.breakStrain = r.positive("breakStrain");
  if (c.breakable && !std::isfinite(c.breakForce) && !std::isfinite(c.breakStrain))
    fail(r.at("breakable"), "a breakable cluster needs breakForce or breakStrain");
  return c;
}

Policies readPolicies(const Reader& parent) {
  Policies p;
  if (!parent.has("policies")) return p;
  const Reader r(parent.raw("policies"), parent.at("policies"),
                 {"impact", "rest", "fracture", "regionOfInterest", "budget"});
  if (r.has("impact")) {
    const Reader q(r.raw("impact"), r.at("impact"), {"threshold"});
    p.impact.enabled = true;
    p.impact.threshold = q.positive("threshold", p.impact.threshold);
  }
  if (r.has("rest")) {
    const Reader q(r.raw("rest"), r.at("rest"), {"residual", "strainRate", "speed", "frames"});
    p.rest.enabled = true;
    p.rest.residual = q.positive("residual", p.rest.residual);
    p.rest.strainRate = q.positive("strainRate", p.rest.strainRate);
    p.rest.speed = q.positive("speed", p.rest.speed);
    p.rest.frames = q.integer("frames", p.rest.frames, 1, 100000);
  }
  p.fracture.enabled = r.boolean("fracture", false);
  p.regionOfInterest = r.boolean("regionOfInterest", false);
  p.budget = r.boolean("budget", p.budget);
  return p;
}

BodyDesc readBody(const json& j, const std::string& path) {
  const Reader r(j, path,
                 {"name", "shape", "mass", "material", "position", "rotation", "velocity",
                  "angularVelocity", "cluster", "representation", "policies", "grid", "color"});
  BodyDesc b;
  b.name = r.string("name");
  if (b.name.empty()) fail(r.at("name"), "must not be empty");
  b.def.shape = readShape(r, "shape");
  b.def.mass = r.positive("mass");
  b.def.material = readMaterial(r, "material");
  b.def.pose.position = r.vec3("position");
  b.def.pose.orientation = readRotation(r, "rotation");
  b.def.linearVelocity = r.vec3("velocity", Vec3::Zero());
  b.def.angularVelocity = r.vec3("angularVelocity", Vec3::Zero());
  b.def.cluster = readCluster(r);
  b.def.representation = r.choice<Representation>(
      "representation", Representation::Rigid,
      {{"rigid", Representation::Rigid}, {"particles", Representation::Particles}});
  b.def.policies = readPolicies(r);
  if (b.def.policies.fracture.enabled && !b.def.cluster.breakable)
    fail(r.at("policies.fracture"), "needs cluster.breakable = true");
  if (r.has("grid")) {
    const Reader g(r.raw("grid"), r.at("grid"), {"count", "spacing", "rowOffset"});
    const Vec3 count = g.vec3("count");
    for (int i = 0; i < 3; ++i) {
      if (count[i] < 1.0f || count[i] > 1000.0f || count[i] != std::floor(count[i]))
        fail(g.at("count"), "must hold 3 integers in [1, 1000]");
      b.gridCount[i] = int(count[i]);
    }
    b.gridSpacing = g.vec3("spacing");
    b.rowOffset = g.number("rowOffset", 0.0f);
  }
  if (r.has("color")) {
    const Vec3 c = r.vec3("color");
    if ((c.array() < 0.0f).any() || (c.array() > 1.0f).any())
      fail(r.at("color"), "every component must be in [0, 1]");
    b.color = {c.x(), c.y(), c.z()};
  }
  return b;
}

StaticDesc readStatic(const json& j, const std::string& path) {
  const Reader r(j, path, {"type", "normal", "offset", "half", "position", "rotation", "material"});
  StaticDesc s;
  s.type = r.choice<StaticDesc::Type>(
      "type", StaticDesc::Type::Plane,
      {{"plane", StaticDesc::Type::Plane}, {"box", StaticDesc::Type::Box}});
  if (!r.has("type")) fail(r.at("type"), "missing required field");
  s.material = readMaterial(r, "material");
  if (s.type == StaticDesc::Type::Plane) {
    s.normal = r.vec3("normal", Vec3::UnitY());
    if (s.normal.norm() < 1e-6f) fail(r.at("normal"), "must not be zero");
    s.normal.normalize();
    s.offset = r.number("offset", 0.0f);
  } else {
    s.halfExtents = r.positiveVec3("half");
    s.pose.position = r.vec3("position");
    s.pose.orientation = readRotation(r, "rotation");
  }
  return s;
}

template <class F>
void readArray(const Reader& r, const char* key, F&& each) {
  if (!r.has(key)) return;
  const json& a = r.raw(key);
  if (!a.is_array()) fail(r.at(key), "must be an array");
  for (std::size_t i = 0; i < a.size(); ++i) each(a[i], r.at(key) + "[" + std::to_string(i) + "]");
}

Scene readScene(const json& j) {
  const Reader r(j, "",
                 {"name", "description", "seconds", "world", "camera", "static", "bodies", "ropes",
                  "regionOfInterest"});
  Scene s;
  s.name = r.string("name");
  s.description = r.string("description", "");
  s.seconds = r.positive("seconds", s.seconds);
  if (s.seconds > 3600.0f) fail("seconds", "must be at most 3600");
  if (r.has("world")) {
    const Reader w(r.raw("world"), "world",
                   {"dt", "substeps", "solverIterations", "gravity", "particleBudget"});
    s.settings.fixedDt = w.positive("dt", s.settings.fixedDt);
    if (s.settings.fixedDt > 0.1f) fail("world.dt", "must be at most 0.1 s");
    s.settings.substeps = w.integer("substeps", s.settings.substeps, 1, 1000);
    s.settings.solverIterations =
        w.integer("solverIterations", s.settings.solverIterations, 1, 1000);
    s.settings.gravity = w.vec3("gravity", s.settings.gravity);
    if (w.has("particleBudget"))
      s.settings.particleBudget = std::uint32_t(w.integer("particleBudget", 0, 1, 100000000));
  }
  if (r.has("camera")) {
    const Reader c(r.raw("camera"), "camera", {"eye", "target", "fov"});
    s.camera.eye = c.vec3("eye");
    s.camera.target = c.vec3("target");
    s.camera.fovDegrees = c.number("fov", s.camera.fovDegrees);
    if (s.camera.fovDegrees <= 1.0f || s.camera.fovDegrees >= 170.0f)
      fail("camera.fov", "must be in (1, 170) degrees, got " + show(s.camera.fovDegrees));
    if ((s.camera.eye - s.camera.target).norm() < 1e-3f)
      fail("camera.target", "must differ from camera.eye");
  }
  readArray(r, "static",
            [&](const json& e, const std::string& p) { s.statics.push_back(readStatic(e, p)); });
  readArray(r, "bodies", [&](const json& e, const std::string& p) {
    BodyDesc b = readBody(e, p);
    for (const BodyDesc& o : s.bodies)
      if (o.name == b.name) fail(p + ".name", "duplicate body name \"" + b.name + "\"");
    s.bodies.push_back(std::move(b));
  });
  if (s.bodies.empty()) fail("bodies", "must hold at least one body");
  auto single = [&](const std::string& name, const std::string& p) {
    if (name.empty()) return;
    for (const BodyDesc& b : s.bodies)
      if (b.name == name) {
        if (b.gridCount != std::array{1, 1, 1})
          fail(p, "body \"" + name + "\" is a grid; a rope needs a single body");
        return;
      }
    fail(p, "no body named \"" + name + "\"");
  };
  readArray(r, "ropes", [&](const json& e, const std::string& p) {
    const Reader q(e, p,
                   {"from", "to", "segments", "mass", "radius", "compliance", "material",
                    "startBody", "endBody"});
    RopeDesc d;
    d.from = q.vec3("from");
    d.to = q.vec3("to");
    if ((d.to - d.from).norm() < 1e-4f) fail(q.at("to"), "must differ from 'from'");
    d.segments = q.integer("segments", d.segments, 1, 10000);
    d.mass = q.positive("mass", d.mass);
    d.radius = q.positive("radius", d.radius);
    d.compliance = q.nonNegative("compliance", d.compliance);
    d.material = readMaterial(q, "material");
    d.startBody = q.string("startBody", "");
    d.endBody = q.string("endBody", "");
    single(d.startBody, q.at("startBody"));
    single(d.endBody, q.at("endBody"));
    s.ropes.push_back(std::move(d));
  });
  if (r.has("regionOfInterest")) {
    const Reader q(r.raw("regionOfInterest"), "regionOfInterest", {"from", "to", "radius"});
    RegionDesc d;
    d.from = q.vec3("from");
    d.to = q.vec3("to", d.from);
    d.radius = q.positive("radius");
    s.region = d;
  }
  return s;
}

}  // namespace

Scene parseScene(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error(source + ": (json): " + e.what());
  }
  Scene s;
  try {
    s = readScene(j);
  } catch (const FieldError& e) {
    throw Error(source + ": " + e.path + ": " + e.reason);
  }
  s.source = source;
  // Build it once per mode: whatever HybridWorld refuses is refused now, not halfway through a
  // comparison.
  for (Mode m : kAllModes) {
    try {
      SceneWorld check(s, m);
    } catch (const Error& e) {
      throw Error(source + ": " + e.what());
    }
  }
  return s;
}

Scene loadScene(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return parseScene(text.str(), file.string());
}

std::filesystem::path bundledScenesDirectory() {
  if (const char* dir = std::getenv("CHIMERA_SCENES_DIR"); dir && *dir) return dir;
  return CHIMERA_SCENES_SOURCE_DIR;
}

std::vector<std::string> bundledSceneNames() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(bundledScenesDirectory(), ec))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

Scene loadBundledScene(const std::string& nameOrPath) {
  if (nameOrPath.ends_with(".json")) return loadScene(nameOrPath);
  const std::filesystem::path file = bundledScenesDirectory() / (nameOrPath + ".json");
  if (!std::filesystem::exists(file)) {
    std::string list;
    for (const std::string& n : bundledSceneNames()) list += (list.empty() ? "" : ", ") + n;
    throw Error(file.string() + ": no such scene \"" + nameOrPath + "\" (bundled: " + list + ")");
  }
  return loadScene(file);
}

}  // namespace chimera::scenes
