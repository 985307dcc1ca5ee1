// Scene loading: JSON -> Scene, every field checked, nothing returned until all of it is valid.
//
// Each object is read through a Reader that knows its path ("bodies[2].shape.half") and the
// keys it accepts: a misspelt key is an error, not a silently ignored field. Values are checked
// here for what the file format promises (types, ranges, names); then the scene is built once
// in every mode in scratch worlds, so anything HybridWorld would refuse (a shape that cannot
// be sampled, say) is found at load time too, with the body's index and name.
//
// Limits (chimera/hybrid/limits.h) bound every number a scene declares, so a scene that loads
// can run to completion in single precision: sizes, masses, the world extent, speeds, gravity,
// dt, sub-steps, steps per run, bodies and particles. Whatever the JSON library throws
// (syntax, a number beyond double range, a wrong type) is turned into the same
// "file: field: reason" error: the parser tracks the path it is at, so even "1e400" names its
// field.
#include "scene.h"

#include "scene_world.h"

#include <chimera/bridge/bullet_translation.h>
#include <chimera/hybrid/limits.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <sstream>
#include <vector>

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

std::string show(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Throws unless lo <= v <= hi, naming the limits.h constants that set the bounds.
void limit(const std::string& path, double v, double lo, double hi, const char* unit,
           const char* names) {
  if (!(v >= lo && v <= hi))
    fail(path, show(v) + " is outside [" + show(lo) + ", " + show(hi) + "]" + (*unit ? " " : "") +
                   unit + " (" + names + ")");
}

void sizeLimit(const std::string& path, double v) {
  limit(path, v, limits::kMinSize, limits::kMaxSize, "m", "limits::kMinSize, kMaxSize");
}

void extentLimit(const std::string& path, const Vec3& x) {
  for (int i = 0; i < 3; ++i)
    if (!(std::abs(x[i]) <= limits::kMaxCoordinate))
      fail(path, "component " + std::to_string(i) + " = " + show(x[i]) +
                     " m is beyond the world extent " + show(limits::kMaxCoordinate) +
                     " m (limits::kMaxCoordinate)");
}

void massLimit(const std::string& path, double m) {
  limit(path, m, limits::kMinMass, limits::kMaxMass, "kg", "limits::kMinMass, kMaxMass");
}

// The path of the value the JSON parser is reading ("bodies[2].mass"), kept by a parser
// callback, so an exception the parser throws midway names the field it stood in.
class JsonPath {
 public:
  json::parser_callback_t callback() {
    return [this](int, json::parse_event_t event, json& parsed) {
      switch (event) {
        case json::parse_event_t::object_start:
          nextValue();
          frames_.push_back({false, -1, {}});
          break;
        case json::parse_event_t::array_start:
          nextValue();
          frames_.push_back({true, -1, {}});
          break;
        case json::parse_event_t::key:
          if (!frames_.empty() && parsed.is_string())
            frames_.back().key = parsed.get<std::string>();
          break;
        case json::parse_event_t::value:
          nextValue();
          valueDone();
          break;
        case json::parse_event_t::object_end:
        case json::parse_event_t::array_end:
          if (!frames_.empty()) frames_.pop_back();
          valueDone();
          break;
      }
      return true;
    };
  }
  /// Empty between the members of the top-level object (or outside it).
  std::string path() const {
    std::string p;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      if (f.array) {
        // The innermost array is reading the element after the last one it finished.
        const long index = i + 1 == frames_.size() ? f.index + 1 : f.index;
        p += "[" + std::to_string(index) + "]";
      } else if (!f.key.empty()) {
        p += (p.empty() ? "" : ".") + f.key;
      }
    }
    return p;
  }

 private:
  struct Frame {
    bool array = false;
    long index = -1;
    std::string key;
  };
  void nextValue() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }
  // A member's value is complete: between members the path is the object's own.
  void valueDone() {
    if (!frames_.empty() && !frames_.back().array) frames_.back().key.clear();
  }
  std::vector<Frame> frames_;
};

// The JSON library's message without its "[json.exception.parse_error.101] " prefix, plus
// which kind of failure it was.
std::string jsonReason(const json::exception& e) {
  std::string what = e.what();
  if (const std::size_t close = what.find("] ");
      what.starts_with("[json.exception.") && close != std::string::npos)
    what = what.substr(close + 2);
  if (dynamic_cast<const json::out_of_range*>(&e)) return "number or index out of range: " + what;
  if (dynamic_cast<const json::parse_error*>(&e)) return "malformed JSON: " + what;
  return what;
}

class Reader {
 public:
  Reader(const json& j, std::string path, std::initializer_list<const char*> allowed)
      : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) fail(path_.empty() ? "(top level)" : path_, "must be an object");
    for (const auto& item : j_.items()) {
      const std::string& key = item.key();  // not a structured binding: clang 14 cannot capture one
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
  limit(q.at("friction"), m.friction, 0.0, limits::kMaxFriction, "", "limits::kMaxFriction");
  m.restitution = q.unit("restitution", m.restitution);
  return m;
}

int readAxis(const Reader& r) {
  return r.choice<int>("axis", 1, {{"x", 0}, {"y", 1}, {"z", 2}});
}

bridge::ShapeDesc readShape(const Reader& parent, const char* key) {
  const Reader r(parent.raw(key), parent.at(key), {"type", "half", "radius", "halfHeight", "axis"});
  const std::string type = r.string("type");
  auto radius = [&] {
    const float v = r.positive("radius");
    sizeLimit(r.at("radius"), v);
    return v;
  };
  auto halfHeight = [&](bool zeroAllowed) {
    const float v = zeroAllowed ? r.nonNegative("halfHeight") : r.positive("halfHeight");
    if (zeroAllowed)
      limit(r.at("halfHeight"), v, 0.0, limits::kMaxSize, "m", "limits::kMaxSize");
    else
      sizeLimit(r.at("halfHeight"), v);
    return v;
  };
  if (type == "box") {
    const Vec3 half = r.positiveVec3("half");
    for (int i = 0; i < 3; ++i) sizeLimit(r.at("half"), half[i]);
    return bridge::ShapeDesc::box(half);
  }
  if (type == "sphere") return bridge::ShapeDesc::sphere(radius());
  if (type == "capsule") {
    const float rad = radius(), hh = halfHeight(true);
    return bridge::ShapeDesc::capsule(rad, hh, readAxis(r));
  }
  if (type == "cylinder") {
    const float rad = radius(), hh = halfHeight(false);
    return bridge::ShapeDesc::cylinder(rad, hh, readAxis(r));
  }
  if (type == "cone") {
    const float rad = radius(), hh = halfHeight(false);
    return bridge::ShapeDesc::cone(rad, hh, readAxis(r));
  }
  fail(r.at("type"),
       "unknown shape \"" + type + "\" (expected one of: box, sphere, capsule, cylinder, cone)");
}

template <class F>
void readArray(const Reader& r, const char* key, F&& each) {
  if (!r.has(key)) return;
  const json& a = r.raw(key);
  if (!a.is_array()) fail(r.at(key), "must be an array");
  for (std::size_t i = 0; i < a.size(); ++i) each(a[i], r.at(key) + "[" + std::to_string(i) + "]");
}

bridge::ClusterSettings readCluster(const Reader& parent) {
  bridge::ClusterSettings c;
  if (!parent.has("cluster")) return c;
  const Reader r(
      parent.raw("cluster"), parent.at("cluster"),
      {"radius", "model", "stiffness", "diagonalLinks", "compliance", "breakable", "breakForce",
       "breakStrain", "minFragment", "smallFragments", "debrisLifetime", "preFracture"});
  c.particleRadius = r.positive("radius", c.particleRadius);
  sizeLimit(r.at("radius"), c.particleRadius);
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
  c.minFragmentParticles =
      std::uint32_t(r.integer("minFragment", int(c.minFragmentParticles), 1, 1000000));
  if (c.breakable && !std::isfinite(c.breakForce) && !std::isfinite(c.breakStrain))
    fail(r.at("breakable"), "a breakable cluster needs breakForce or breakStrain");
  c.smallFragments = r.choice<bridge::SmallFragments>(
      "smallFragments", c.smallFragments,
      {{"merge", bridge::SmallFragments::Merge}, {"debris", bridge::SmallFragments::Debris}});
  c.debrisLifetime = r.positive("debrisLifetime", c.debrisLifetime);
  limit(r.at("debrisLifetime"), c.debrisLifetime, 0.0, limits::kMaxRunSeconds, "s",
        "limits::kMaxRunSeconds");
  if (r.has("preFracture")) {
    const Reader f(r.raw("preFracture"), r.at("preFracture"), {"seeds", "pieces", "weakening"});
    bridge::PreFracture& pf = c.preFracture;
    pf.pieces = std::uint32_t(f.integer("pieces", 0, 0, 4096));
    pf.weakening = f.positive("weakening", pf.weakening);
    if (pf.weakening > 1.0f)
      fail(f.at("weakening"), "must be in (0, 1], got " + show(pf.weakening));
    readArray(f, "seeds", [&](const json& e, const std::string& where) {
      if (!e.is_array() || e.size() != 3) fail(where, "must be an array of 3 numbers");
      Vec3 p;
      for (int i = 0; i < 3; ++i) {
        if (!e[std::size_t(i)].is_number()) fail(where, "must be an array of 3 numbers");
        const double d = e[std::size_t(i)].get<double>();
        if (!std::isfinite(d) || std::abs(d) > 1e30) fail(where, "must be finite");
        p[i] = float(d);
      }
      extentLimit(where, p);
      pf.seeds.push_back(p);
    });
    if (pf.seeds.size() > 4096) fail(f.at("seeds"), "at most 4096 seeds");
    if (!pf.enabled()) fail(r.at("preFracture"), "needs seeds or pieces >= 2");
    if (c.model == bridge::ClusterModel::ShapeMatching)
      fail(r.at("preFracture"), "needs links: model must be distanceNetwork or both");
    if (!c.breakable) fail(r.at("preFracture"), "needs breakable: true");
  }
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
  const Reader r(
      j, path,
      {"name", "shape", "mass", "material", "position", "rotation", "velocity", "angularVelocity",
       "cluster", "representation", "policies", "grid", "color", "ccd"});
  BodyDesc b;
  b.name = r.string("name");
  if (b.name.empty()) fail(r.at("name"), "must not be empty");
  b.def.shape = readShape(r, "shape");
  b.def.mass = r.positive("mass");
  massLimit(r.at("mass"), b.def.mass);
  b.def.material = readMaterial(r, "material");
  b.def.pose.position = r.vec3("position");
  extentLimit(r.at("position"), b.def.pose.position);
  b.def.pose.orientation = readRotation(r, "rotation");
  b.def.linearVelocity = r.vec3("velocity", Vec3::Zero());
  limit(r.at("velocity"), b.def.linearVelocity.norm(), 0.0, limits::kMaxSpeed, "m/s",
        "limits::kMaxSpeed");
  b.def.angularVelocity = r.vec3("angularVelocity", Vec3::Zero());
  limit(r.at("angularVelocity"), b.def.angularVelocity.norm(), 0.0, limits::kMaxAngularSpeed,
        "rad/s", "limits::kMaxAngularSpeed");
  b.def.cluster = readCluster(r);
  b.def.representation = r.choice<Representation>(
      "representation", Representation::Rigid,
      {{"rigid", Representation::Rigid}, {"particles", Representation::Particles}});
  b.def.policies = readPolicies(r);
  b.def.ccd = r.boolean("ccd", b.def.ccd);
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
    const double copies = double(b.gridCount[0]) * b.gridCount[1] * b.gridCount[2];
    limit(g.at("count"), copies, 1.0, double(limits::kMaxBodies), "bodies", "limits::kMaxBodies");
    // The copies farthest out (the rows with the offset included) stay within the world.
    for (int y : {0, 1, b.gridCount[1] - 1}) {
      if (y >= b.gridCount[1]) continue;
      for (int x : {0, b.gridCount[0] - 1})
        for (int z : {0, b.gridCount[2] - 1})
          extentLimit(g.at("spacing"),
                      b.def.pose.position +
                          Vec3(b.gridSpacing.x() * float(x) + (y % 2 ? b.rowOffset : 0.0f),
                               b.gridSpacing.y() * float(y), b.gridSpacing.z() * float(z)));
    }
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
    limit(r.at("offset"), s.offset, -limits::kMaxCoordinate, limits::kMaxCoordinate, "m",
          "limits::kMaxCoordinate, the world extent");
  } else {
    s.halfExtents = r.positiveVec3("half");
    for (int i = 0; i < 3; ++i)
      limit(r.at("half"), s.halfExtents[i], limits::kMinSize, limits::kMaxStaticSize, "m",
            "limits::kMinSize, kMaxStaticSize");
    s.pose.position = r.vec3("position");
    extentLimit(r.at("position"), s.pose.position);
    s.pose.orientation = readRotation(r, "rotation");
  }
  return s;
}

Scene readScene(const json& j) {
  const Reader r(j, "",
                 {"name", "description", "seconds", "world", "camera", "static", "bodies", "ropes",
                  "regionOfInterest"});
  Scene s;
  s.name = r.string("name");
  s.description = r.string("description", "");
  s.seconds = r.positive("seconds", s.seconds);
  limit("seconds", s.seconds, 0.0, limits::kMaxRunSeconds, "s", "limits::kMaxRunSeconds");
  if (r.has("world")) {
    const Reader w(r.raw("world"), "world",
                   {"dt", "substeps", "solverIterations", "gravity", "particleBudget",
                    "maxFracturesPerStep", "maxSwitchesPerStep"});
    s.settings.fixedDt = w.positive("dt", s.settings.fixedDt);
    limit("world.dt", s.settings.fixedDt, limits::kMinDt, limits::kMaxDt, "s",
          "limits::kMinDt, kMaxDt");
    s.settings.substeps = w.integer("substeps", s.settings.substeps, 1, limits::kMaxSubsteps);
    s.settings.solverIterations =
        w.integer("solverIterations", s.settings.solverIterations, 1, limits::kMaxSolverIterations);
    s.settings.gravity = w.vec3("gravity", s.settings.gravity);
    limit("world.gravity", s.settings.gravity.norm(), 0.0, limits::kMaxGravity, "m/s^2",
          "limits::kMaxGravity");
    if (w.has("particleBudget"))
      s.settings.particleBudget = std::uint32_t(w.integer("particleBudget", 0, 1, 100000000));
    // Per-step budgets of work (0: unlimited).
    s.settings.maxFracturesPerStep =
        std::uint32_t(w.integer("maxFracturesPerStep", 0, 0, int(limits::kMaxBodies)));
    s.settings.maxSwitchesPerStep =
        std::uint32_t(w.integer("maxSwitchesPerStep", 0, 0, int(limits::kMaxBodies)));
  }
  // The run a comparison makes: seconds at dt, a bounded number of steps.
  limit("seconds", std::ceil(double(s.seconds) / double(s.settings.fixedDt)), 1.0,
        double(limits::kMaxStepsPerRun), "steps at world.dt", "limits::kMaxStepsPerRun");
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
    extentLimit(q.at("from"), d.from);
    d.to = q.vec3("to");
    extentLimit(q.at("to"), d.to);
    if ((d.to - d.from).norm() < 1e-4f) fail(q.at("to"), "must differ from 'from'");
    d.segments = q.integer("segments", d.segments, 1, 10000);
    d.mass = q.positive("mass", d.mass);
    massLimit(q.at("mass"), d.mass);
    d.radius = q.positive("radius", d.radius);
    sizeLimit(q.at("radius"), d.radius);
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
    extentLimit(q.at("from"), d.from);
    d.to = q.vec3("to", d.from);
    extentLimit(q.at("to"), d.to);
    d.radius = q.positive("radius");
    // From anywhere in the world, a radius of twice the extent covers all of it.
    limit(q.at("radius"), d.radius, 0.0, 2.0 * limits::kMaxCoordinate, "m",
          "2 limits::kMaxCoordinate");
    s.region = d;
  }
  return s;
}

// Bodies (grids expanded) and particles of the all-particles run, checked against the limits
// before anything is built: a grid of 1000^3 boxes, or boxes sampled at a tiny radius, is
// refused instead of exhausting memory. Each cluster is sampled once here (grid copies share
// it); a body whose sampling fails is left to the build below, which reports why.
void checkCounts(const Scene& s) {
  std::size_t bodies = 0;
  for (const BodyDesc& b : s.bodies)
    bodies +=
        std::size_t(b.gridCount[0]) * std::size_t(b.gridCount[1]) * std::size_t(b.gridCount[2]);
  limit("bodies", double(bodies), 1.0, double(limits::kMaxBodies), "bodies (grids expanded)",
        "limits::kMaxBodies");
  double particles = 0.0;
  for (const RopeDesc& r : s.ropes) particles += double(r.segments + 1);
  for (std::size_t i = 0; i < s.bodies.size(); ++i) {
    const BodyDesc& b = s.bodies[i];
    bridge::ClusterSettings c = b.def.cluster;
    c.maxParticles = std::uint32_t(std::min<std::size_t>(c.maxParticles, limits::kMaxParticles));
    std::size_t n = 0;
    try {
      // The inertia the body gets (Bullet's): the sampler's radius, so the count, depends on it.
      n = bridge::buildClusterTemplate(
              b.def.shape, {b.def.mass, bridge::bulletLocalInertia(b.def.shape, b.def.mass)}, c)
              ->size();
    } catch (const Error&) {
      continue;
    }
    particles += double(n) * double(b.gridCount[0]) * b.gridCount[1] * b.gridCount[2];
    if (particles > double(limits::kMaxParticles))
      fail("bodies[" + std::to_string(i) + "] (" + b.name + ")",
           "brings the all-particles run to " + show(particles) + " particles, above " +
               show(double(limits::kMaxParticles)) + " (limits::kMaxParticles)");
  }
}

}  // namespace

Scene parseScene(const std::string& text, const std::string& source) {
  json j;
  JsonPath where;
  try {
    j = json::parse(text, where.callback());
  } catch (const json::exception& e) {
    // parse_error (syntax), out_of_range (a number beyond double range, e.g. 1e400) and the
    // rest: the path is where the parser stood.
    const std::string path = where.path();
    throw Error(source + ": " + (path.empty() ? "(json)" : path) + ": " + jsonReason(e));
  }
  Scene s;
  try {
    s = readScene(j);
    checkCounts(s);
  } catch (const FieldError& e) {
    throw Error(source + ": " + e.path + ": " + e.reason);
  } catch (const json::exception& e) {
    // The Reader checks types before converting, so this is a safety net (type_error,
    // invalid_iterator, other_error): still the promised error, never std::terminate.
    throw Error(source + ": (json): " + jsonReason(e));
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
