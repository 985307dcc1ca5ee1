// The API driver of api_driver.h. Scenes stay small (a plane, at most kMaxLiveBodies bodies,
// coarse particles of 0.1 m, one or two sub-steps) so thousands of sequences run in seconds.
// Valid values stay within chimera/hybrid/limits.h; invalid ones are those HybridWorld must
// refuse today (non-finite numbers, non-positive masses and sizes, stale ids, empty regions).
#include "api_driver.h"

#include <chimera/hybrid/limits.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

namespace chimera::fuzz {

std::uint32_t SeededSource::bits() {
  std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return std::uint32_t((z ^ (z >> 31)) & 0xffffu);
}

std::uint32_t ByteSource::bits() {
  std::uint32_t v = 0;
  for (int i = 0; i < 2; ++i) v = (v << 8) | (pos_ < size_ ? data_[pos_++] : 0u);
  return v;
}

namespace {

constexpr std::size_t kMaxLiveBodies = 8;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

bool finite(const Vec3& v) {
  return v.allFinite();
}

std::string str(const Vec3& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

std::string str(BodyId id) {
  return "#" + std::to_string(id.index) + "g" + std::to_string(id.generation);
}

class Driver {
 public:
  Driver(DecisionSource& src, bool check, TemplateCache* cache)
      : src_(src), check_(check), cache_(cache), world_(settings()) {
    world_.addStaticPlane(Vec3::UnitY(), 0.0f, Material{0.5f, 0.0f});
  }

  SequenceResult run(int maxCalls) {
    for (int i = 0; i < maxCalls && !src_.exhausted(); ++i) {
      oneCall();
      ++result_.calls;
      if (check_) checkQueries();
    }
    result_.finalHash = world_.stateHash();
    return result_;
  }

 private:
  HybridSettings settings() {
    HybridSettings s;
    s.substeps = 1 + int(src_.below(2));
    s.solverIterations = 4;
    s.fixedDt = src_.chance(50) ? 1.0f / 60.0f : 1.0f / 30.0f;
    if (src_.chance(20)) s.particleBudget = 20 + src_.below(60);
    if (src_.chance(20)) s.gravity = Vec3(src_.uniform(-3, 3), -src_.uniform(0, 30), 0);
    return s;
  }

  // ---- random values ----
  float any(float lo, float hi) { return src_.uniform(lo, hi); }
  Vec3 vec(float lo, float hi) { return Vec3(any(lo, hi), any(lo, hi), any(lo, hi)); }
  // A component that is sometimes not finite: `bad` says whether it was made so.
  Vec3 maybeBad(Vec3 v, bool& bad) {
    if (src_.chance(4)) {
      v[int(src_.below(3))] = src_.chance(50) ? kNaN : (src_.chance(50) ? kInf : -kInf);
      bad = true;
    }
    return v;
  }
  Vec3 worldPoint() { return Vec3(any(-2, 2), any(0.1f, 3), any(-2, 2)); }

  bridge::ShapeDesc shape(DecisionSource& r) {
    auto any = [&r](float lo, float hi) { return r.uniform(lo, hi); };
    switch (r.below(6)) {
      case 0:
        return bridge::ShapeDesc::sphere(any(0.12f, 0.35f));
      case 1:
        return bridge::ShapeDesc::capsule(any(0.12f, 0.25f), any(0, 0.3f), int(r.below(3)));
      case 2:
        return bridge::ShapeDesc::cylinder(any(0.15f, 0.3f), any(0.15f, 0.3f), int(r.below(3)));
      case 3:
        return bridge::ShapeDesc::cone(any(0.2f, 0.35f), any(0.2f, 0.35f), int(r.below(3)));
      default:
        return bridge::ShapeDesc::box(
            Vec3(any(0.12f, 0.35f), any(0.12f, 0.35f), any(0.12f, 0.35f)));
    }
  }

  BodyId pickLive() {
    return live_.empty() ? BodyId{} : live_[src_.below(std::uint32_t(live_.size()))];
  }
  // An id that names no live body: a destroyed one, a forged generation or a default id.
  BodyId pickStale() {
    const std::uint32_t k = src_.below(3);
    if (k == 0 && !dead_.empty()) return dead_[src_.below(std::uint32_t(dead_.size()))];
    if (k == 1 && !live_.empty()) {
      BodyId id = pickLive();
      id.generation += 1 + src_.below(3);
      if (!isLive(id)) return id;
    }
    if (src_.chance(50)) {
      // An index beyond the first hundred bodies, generation 0: unknown, unless a sequence that
      // made more bodies (fractures add some) has it live (seed 7000269 under clang's ASan).
      const BodyId id{std::uint32_t(100 + src_.below(50)), 0};
      if (!isLive(id)) return id;
    }
    return BodyId{};
  }
  bool isLive(BodyId id) const { return std::find(live_.begin(), live_.end(), id) != live_.end(); }

  // ---- bookkeeping ----
  [[noreturn]] void violation(const std::string& what) {
    std::string log;
    for (const std::string& c : log_) log += "\n  " + c;
    throw PropertyViolation(what + "\nafter " + std::to_string(result_.calls) + " calls:" + log);
  }
  void note(std::string call) {
    if (!check_) return;
    if (log_.size() == 40) log_.erase(log_.begin());
    log_.push_back(std::to_string(result_.calls) + ": " + std::move(call));
  }

  // Runs a call that may be refused. `mustRefuse`: the input is invalid (non-finite values,
  // stale ids), so it must throw chimera::Error. A refused call leaves the world unchanged.
  template <class F>
  bool attempt(const std::string& what, bool mustRefuse, F&& call) {
    note(what + (mustRefuse ? "  [must be refused]" : ""));
    const std::uint64_t before = check_ ? world_.stateHash() : 0;
    const std::size_t bodiesBefore = world_.bodyCount();
    try {
      call();
    } catch (const Error& e) {
      ++result_.rejected;
      if (check_) {
        if (world_.stateHash() != before)
          violation(what + ": refused (" + e.what() + ") but stateHash changed");
        if (world_.bodyCount() != bodiesBefore)
          violation(what + ": refused (" + e.what() + ") but the body count changed");
      }
      return false;
    } catch (const std::exception& e) {
      violation(what + ": threw a non-chimera::Error exception: " + e.what());
    }
    if (mustRefuse && check_) violation(what + ": invalid input accepted");
    return true;
  }

  void oneCall() {
    const std::uint32_t op = src_.below(100);
    if (op < 28) return step();
    if (op < 40) return create();
    if (op < 45) return destroy();
    if (op < 55) return requestSwitch();
    if (op < 62) return impulse();
    if (op < 67) return force();
    if (op < 73) return velocity();
    if (op < 78) return rope();
    if (op < 83) return regions();
    if (op < 93) return staleCall();
    if (op < 96) return statics();
    return queryEverything();
  }

  void step() {
    note("step()");
    const HybridStepReport& r = world_.step();
    ++result_.steps;
    result_.switches += int(r.switches.size());
    result_.fractures += int(r.fractures.size());
    for (const FractureEvent& f : r.fractures) {
      live_.erase(std::remove(live_.begin(), live_.end(), f.parent), live_.end());
      dead_.push_back(f.parent);
      for (BodyId id : f.fragments) live_.push_back(id);
    }
    if (!check_) return;
    for (const SwitchEvent& e : r.switches) checkSwitch(e);
    for (const FractureEvent& f : r.fractures) checkFracture(f);
    for (BodyId id : r.quarantined)
      if (!world_.contains(id)) violation("quarantined body " + str(id) + " is not live");
    checkTable();
  }

  // The bridge's own bounds for an exact conversion: float rounding of momenta summed over the
  // particles, relative 1e-4 (linear) and 1e-3 (angular, which also carries the fit's
  // rotation), with an absolute floor for bodies nearly at rest: 1e-5 kg m/s, 1e-5 kg m^2/s.
  void checkSwitch(const SwitchEvent& e) {
    const bridge::ConversionReport& c = e.report;
    const double dp = (c.linearMomentumAfter - c.linearMomentumBefore).norm();
    const double dl = (c.angularMomentumAfter - c.angularMomentumBefore).norm();
    const double p = std::max(c.linearMomentumBefore.norm(), c.linearMomentumAfter.norm());
    const double l = std::max(c.angularMomentumBefore.norm(), c.angularMomentumAfter.norm());
    if (!std::isfinite(dp) || !std::isfinite(dl) || dp > 1e-4 * p + 1e-5 || dl > 1e-3 * l + 1e-5) {
      std::ostringstream s;
      s << "switch of " << str(e.body) << " (cause " << int(e.cause) << ", to " << int(e.to)
        << ", free flight " << e.freeFlight << "): momentum not conserved: |dp| " << dp << " of "
        << p << ", |dL| " << dl << " of " << l;
      violation(s.str());
    }
  }
  void checkFracture(const FractureEvent& f) {
    const double dp = (f.linearMomentumAfter - f.linearMomentumBefore).norm();
    const double dl = (f.angularMomentumAfter - f.angularMomentumBefore).norm();
    const double p = f.linearMomentumBefore.norm(), l = f.angularMomentumBefore.norm();
    if (!std::isfinite(dp) || !std::isfinite(dl) || dp > 1e-4 * p + 1e-5 || dl > 1e-3 * l + 1e-5) {
      std::ostringstream s;
      s << "fracture of " << str(f.parent) << " into " << f.fragments.size()
        << " fragments: momentum not conserved: |dp| " << dp << " of " << p << ", |dL| " << dl
        << " of " << l;
      violation(s.str());
    }
    if (world_.contains(f.parent)) violation("fractured parent " + str(f.parent) + " still live");
  }

  // The world's bodies are exactly those the driver tracks, in index order.
  void checkTable() {
    std::vector<BodyId> mine = live_;
    std::sort(mine.begin(), mine.end(), [](BodyId a, BodyId b) { return a.index < b.index; });
    if (world_.bodies() != mine)
      violation("body table: the world lists " + std::to_string(world_.bodyCount()) +
                " bodies, the driver tracks " + std::to_string(mine.size()));
    for (BodyId id : dead_)
      if (world_.contains(id)) violation("destroyed id " + str(id) + " is live again");
  }

  void create() {
    if (live_.size() >= kMaxLiveBodies) return destroy();
    BodyDef d;
    // What the cluster template depends on (shape, mass, cluster settings, material) comes from
    // `r`: with a cache, kind k of a fixed catalogue (the same in every sequence); without, the
    // sequence's own decisions (in the order of the releases before the cache, so that saved
    // seeds and fuzzer inputs still replay the same calls).
    const std::uint32_t k = cache_ ? src_.below(TemplateCache::kKinds) : 0;
    SeededSource kindSource(0x6b696e64u + k);
    DecisionSource& r = cache_ ? static_cast<DecisionSource&>(kindSource) : src_;
    d.shape = shape(r);
    d.mass = r.uniform(0.2f, 5.0f);
    d.pose.position = worldPoint();
    d.pose.orientation =
        Quat(Eigen::AngleAxisf(any(-3, 3), Vec3(any(-1, 1), any(-1, 1), 1).normalized()));
    d.linearVelocity = src_.chance(10) ? vec(-100, 100) : vec(-3, 3);
    d.angularVelocity = vec(-3, 3);
    d.cluster.particleRadius = r.chance(50) ? 0.1f : 0.12f;
    d.cluster.model = bridge::ClusterModel(r.below(3));
    if (r.chance(30)) {
      d.cluster.breakable = true;
      d.cluster.breakStrain = r.uniform(0.01f, 0.3f);
      d.policies.fracture.enabled = src_.chance(70);
      d.policies.fracture.minParticlesForTemplate = 1 + src_.below(6);
    }
    if (d.cluster.model != bridge::ClusterModel::ShapeMatching)
      d.cluster.linkCompliance = r.chance(50) ? 0.0f : r.uniform(0, 1e-3f);
    d.representation = src_.chance(40) ? Representation::Particles : Representation::Rigid;
    d.policies.impact.enabled = src_.chance(30);
    d.policies.impact.threshold = any(0.5f, 5);
    d.policies.rest.enabled = src_.chance(30);
    d.policies.rest.frames = 1 + int(src_.below(10));
    d.policies.regionOfInterest = src_.chance(20);
    d.policies.budget = src_.chance(80);
    d.material.friction = r.uniform(0, 1);
    d.material.restitution = r.uniform(0, 1);
    // Invalid on purpose, sometimes: each of these HybridWorld must refuse.
    bool bad = false;
    switch (src_.below(14)) {
      case 0:
        d.mass = src_.chance(50) ? -1.0f : kNaN;
        bad = true;
        break;
      case 1:
        d.pose.position = maybeBad(d.pose.position, bad);
        break;
      case 2:
        d.linearVelocity = maybeBad(d.linearVelocity, bad);
        break;
      case 3:
        d.pose.orientation = Quat(2, 0, 0, 0);
        bad = true;
        break;
      case 4:
        d.shape.radius = -0.1f;
        d.shape.halfExtents.x() = 0.0f;
        bad = true;
        break;
      case 5:
        d.material.restitution = 2.0f;
        bad = true;
        break;
      case 6:
        d.cluster.particleRadius = src_.chance(50) ? 0.0f : kNaN;
        bad = true;
        break;
      case 7:
        d.policies.impact.enabled = true;
        d.policies.impact.threshold = -1;
        bad = true;
        break;
      default:
        break;
    }
    // A valid body of a kind sampled before gets that template (BodyDef::clusterTemplate, the
    // caller-supplied path); the first body of a kind lets createBody sample it.
    const bool supplied = cache_ && !bad && cache_->templates[k];
    if (supplied) d.clusterTemplate = cache_->templates[k];
    BodyId made;
    if (attempt("createBody(" + std::string(bridge::toString(d.shape.type)) + ", m " +
                    std::to_string(d.mass) + ", at " + str(d.pose.position) + ", " +
                    (d.representation == Representation::Particles ? "particles" : "rigid") + ")",
                bad, [&] { made = world_.createBody(d); })) {
      if (!world_.contains(made) && check_) violation("createBody returned a dead id");
      if (isLive(made) && check_) violation("createBody returned a live body's id " + str(made));
      live_.push_back(made);
      ++result_.created;
      if (cache_ && !supplied) cache_->templates[k] = world_.clusterTemplate(made);
    }
  }

  void destroy() {
    if (live_.empty()) return create();
    const BodyId id = pickLive();
    if (attempt("destroyBody(" + str(id) + ")", false, [&] { world_.destroyBody(id); })) {
      live_.erase(std::remove(live_.begin(), live_.end(), id), live_.end());
      dead_.push_back(id);
      if (check_) checkTable();
    }
  }

  void requestSwitch() {
    const BodyId id = pickLive();
    const Representation to = src_.chance(50) ? Representation::Particles : Representation::Rigid;
    attempt("requestSwitch(" + str(id) + ", " +
                (to == Representation::Particles ? "particles" : "rigid") + ")",
            !id.isSet(), [&] { world_.requestSwitch(id, to); });
  }

  void impulse() {
    const BodyId id = pickLive();
    bool bad = !id.isSet();
    const Vec3 j = maybeBad(vec(-3, 3), bad), at = maybeBad(worldPoint(), bad);
    attempt("applyImpulse(" + str(id) + ", " + str(j) + ", " + str(at) + ")", bad,
            [&] { world_.applyImpulse(id, j, at); });
  }

  void force() {
    const BodyId id = pickLive();
    bool bad = !id.isSet();
    const Vec3 f = maybeBad(vec(-50, 50), bad), at = maybeBad(worldPoint(), bad);
    attempt("applyForce(" + str(id) + ", " + str(f) + ", " + str(at) + ")", bad,
            [&] { world_.applyForce(id, f, at); });
  }

  void velocity() {
    const BodyId id = pickLive();
    bool bad = !id.isSet();
    const Vec3 v = maybeBad(vec(-5, 5), bad), w = maybeBad(vec(-5, 5), bad);
    attempt("setVelocity(" + str(id) + ", " + str(v) + ", " + str(w) + ")", bad,
            [&] { world_.setVelocity(id, v, w); });
  }

  void rope() {
    if (ropes_.size() >= 3) return step();
    RopeDef r;
    const Vec3 a = worldPoint(), b = a + vec(-0.6f, 0.6f);
    const int n = 2 + int(src_.below(6));
    for (int i = 0; i < n; ++i) r.points.push_back(a + (b - a) * (float(i) / float(n - 1)));
    r.radius = 0.03f;
    r.mass = any(0.02f, 0.2f);
    if (src_.chance(40)) r.startBody = pickLive();
    if (src_.chance(30)) r.endBody = pickLive();
    bool bad = false;
    if (src_.chance(8)) {
      r.points.resize(1);
      bad = true;
    } else if (src_.chance(5)) {
      r.mass = 0.0f;
      bad = true;
    } else if (src_.chance(5)) {
      r.startBody = pickStale();
      bad = r.startBody.isSet();  // an unset id is a free end, not a stale one
    }
    RopeId made;
    if (attempt("createRope(" + std::to_string(r.points.size()) + " points)", bad,
                [&] { made = world_.createRope(r); }))
      ropes_.push_back(made);
  }

  void regions() {
    std::vector<Aabb> boxes;
    std::vector<Vec3> centres;
    std::vector<float> radii;
    bool bad = false;
    for (std::uint32_t i = src_.below(3); i > 0; --i) {
      const Vec3 c = worldPoint(), h = vec(0.2f, 1.5f);
      Aabb box{c - h, c + h};
      if (src_.chance(5)) {
        std::swap(box.min, box.max);  // empty
        bad = true;
      }
      boxes.push_back(box);
    }
    for (std::uint32_t i = src_.below(3); i > 0; --i) {
      centres.push_back(maybeBad(worldPoint(), bad));
      radii.push_back(src_.chance(4) ? (bad = true, -1.0f) : any(0.3f, 2));
    }
    if (src_.chance(4) && !centres.empty()) {
      radii.pop_back();  // sizes disagree
      bad = true;
    }
    attempt("setRegionsOfInterest(" + std::to_string(boxes.size()) + " boxes, " +
                std::to_string(centres.size()) + " spheres)",
            bad, [&] { world_.setRegionsOfInterest(boxes, centres, radii); });
  }

  // Every call that takes a body id, with an id that names no live body: all must refuse.
  void staleCall() {
    const BodyId id = pickStale();
    if (isLive(id)) return;
    ++result_.staleRefused;
    const std::string s = str(id);
    switch (src_.below(16)) {
      case 0:
        attempt("destroyBody(stale " + s + ")", true, [&] { world_.destroyBody(id); });
        break;
      case 1:
        attempt("requestSwitch(stale " + s + ")", true,
                [&] { world_.requestSwitch(id, Representation::Particles); });
        break;
      case 2:
        attempt("applyImpulse(stale " + s + ")", true,
                [&] { world_.applyImpulse(id, Vec3::UnitY(), Vec3::Zero()); });
        break;
      case 3:
        attempt("applyForce(stale " + s + ")", true,
                [&] { world_.applyForce(id, Vec3::UnitY(), Vec3::Zero()); });
        break;
      case 4:
        attempt("setVelocity(stale " + s + ")", true,
                [&] { world_.setVelocity(id, Vec3::Zero(), Vec3::Zero()); });
        break;
      case 5:
        attempt("representation(stale " + s + ")", true, [&] { (void)world_.representation(id); });
        break;
      case 6:
        attempt("transform(stale " + s + ")", true, [&] { (void)world_.transform(id); });
        break;
      case 7:
        attempt("linearVelocity(stale " + s + ")", true, [&] { (void)world_.linearVelocity(id); });
        break;
      case 8:
        attempt("mass(stale " + s + ")", true, [&] { (void)world_.mass(id); });
        break;
      case 9:
        attempt("kineticEnergy(stale " + s + ")", true, [&] { (void)world_.kineticEnergy(id); });
        break;
      case 10:
        attempt("bounds(stale " + s + ")", true, [&] { (void)world_.bounds(id); });
        break;
      case 11:
        attempt("particlePositions(stale " + s + ")", true,
                [&] { (void)world_.particlePositions(id); });
        break;
      case 12:
        attempt("bulletBody(stale " + s + ")", true, [&] { (void)world_.bulletBody(id); });
        break;
      case 13:
        attempt("switchPending(stale " + s + ")", true, [&] { (void)world_.switchPending(id); });
        break;
      case 14:
        attempt("clusterTemplate(stale " + s + ")", true,
                [&] { (void)world_.clusterTemplate(id); });
        break;
      default:
        if (world_.contains(id) && check_) violation("contains(stale " + s + ") is true");
        attempt("ropePositions(unknown rope)", true, [&] {
          (void)world_.ropePositions(RopeId{std::uint32_t(ropes_.size() + src_.below(5))});
        });
        break;
    }
  }

  void statics() {
    if (statics_ >= 3) return queryEverything();
    bool bad = false;
    switch (src_.below(3)) {
      case 0: {
        const Vec3 h = maybeBad(vec(0.1f, 1), bad);
        const Pose p{Vec3(any(-3, 3), any(-0.5f, 0.5f), any(-3, 3)), Quat::Identity()};
        if (attempt("addStaticBox(" + str(h) + ")", bad, [&] { world_.addStaticBox(h, p); }))
          ++statics_;
        break;
      }
      case 1: {
        const Vec3 n = src_.chance(20) ? (bad = true, Vec3(Vec3::Zero()))
                                       : Vec3(any(-0.3f, 0.3f), 1, 0).normalized();
        if (attempt("addStaticPlane(" + str(n) + ")", bad,
                    [&] { world_.addStaticPlane(n, any(-1, 0)); }))
          ++statics_;
        break;
      }
      default: {
        const float y = any(0, 0.5f), x = any(-3, 3);
        const std::array<Vec3, 4> v = {Vec3(x, y, -1), Vec3(x + 1, y, -1), Vec3(x + 1, y, 1),
                                       Vec3(x, y, 1)};
        std::array<std::array<std::uint32_t, 3>, 2> t = {{{0, 2, 1}, {0, 3, 2}}};
        if (src_.chance(20)) {
          t[1][2] = 7;  // out of range
          bad = true;
        }
        if (attempt("addStaticMesh(quad at y " + std::to_string(y) + ")", bad,
                    [&] { world_.addStaticMesh(v, t); }))
          ++statics_;
        break;
      }
    }
  }

  void queryEverything() {
    note("queries");
    if (check_) checkQueries();
  }

  // Every query of every live body and rope is finite.
  void checkQueries() {
    for (BodyId id : live_) {
      auto bad = [&](const char* q) {
        violation(std::string(q) + "(" + str(id) + ") is not finite");
      };
      try {
        const Pose t = world_.transform(id);
        if (!finite(t.position) || !t.orientation.coeffs().allFinite()) bad("transform");
        if (!finite(world_.centerOfMass(id))) bad("centerOfMass");
        if (!finite(world_.linearVelocity(id))) bad("linearVelocity");
        if (!finite(world_.angularVelocity(id))) bad("angularVelocity");
        if (!std::isfinite(world_.mass(id)) || !(world_.mass(id) > 0)) bad("mass");
        if (!finite(world_.linearMomentum(id))) bad("linearMomentum");
        if (!finite(world_.angularMomentum(id))) bad("angularMomentum");
        if (!std::isfinite(world_.kineticEnergy(id))) bad("kineticEnergy");
        const Aabb b = world_.bounds(id);
        if (!finite(b.min) || !finite(b.max)) bad("bounds");
        for (const Vec3& x : world_.particlePositions(id))
          if (!finite(x)) bad("particlePositions");
        (void)world_.representation(id);
        (void)world_.switchPending(id);
        if (!world_.clusterTemplate(id) && world_.representation(id) == Representation::Particles)
          violation("clusterTemplate(" + str(id) + ") is null for a particle body");
        // Spatial queries through the body: whatever they hit is finite and well formed.
        const Vec3 top(world_.centerOfMass(id).x(), b.max.y() + 1.0f, world_.centerOfMass(id).z());
        const Vec3 down(0.0f, b.min.y() - top.y() - 1.0f, 0.0f);
        for (const QueryHit& h : world_.rayCastAll(top, down))
          if (!finite(h.point) || !finite(h.normal) || !(h.fraction >= 0 && h.fraction <= 1) ||
              std::fabs(h.normal.norm() - 1.0f) > 1e-3f ||
              h.target.body.isSet() == h.target.staticGeometry.isSet())
            bad("rayCastAll");
        if (const auto h = world_.sphereCast(top, 0.1f, down))
          if (!finite(h->point) || !finite(h->normal) || !(h->fraction >= 0 && h->fraction <= 1))
            bad("sphereCast");
        (void)world_.overlapAabb(b.empty() ? Aabb{top, top + Vec3::Ones()} : b);
      } catch (const Error& e) {
        violation("query of live body " + str(id) + " threw: " + e.what());
      }
    }
    for (RopeId r : ropes_)
      for (const Vec3& x : world_.ropePositions(r))
        if (!finite(x)) violation("ropePositions(" + std::to_string(r.index) + ") is not finite");
  }

  DecisionSource& src_;
  bool check_;
  TemplateCache* cache_;
  HybridWorld world_;
  std::vector<BodyId> live_, dead_;
  std::vector<RopeId> ropes_;
  int statics_ = 0;
  std::vector<std::string> log_;
  SequenceResult result_;
};

}  // namespace

SequenceResult runApiSequence(DecisionSource& source, int maxCalls, bool check,
                              TemplateCache* cache) {
  Driver d(source, check, cache);
  return d.run(maxCalls);
}

}  // namespace chimera::fuzz
