// Soak: every bundled scene (demos/scenes/*.json) in every mode for 10,000 steps (README.md).
// Each step must keep every body and particle finite, quarantine nothing, lose no body (centre
// bounds entirely below a static plane, or its centre of mass still below it after the last
// step; or a coordinate or speed beyond chimera/hybrid/limits.h; a centre below a plane that
// comes back up is counted, "sunk", not failed) and
// balance the energy ledger:
//   1. its stage entries add up to end - start (double sums of the same samples: 1e-9 relative);
//   2. its end equals the energy summed from the public queries (kineticEnergy, mass,
//      centerOfMass, the particle world's elastic energy and rope particles) within float
//      tolerance: 1e-5 of the summed magnitudes |kinetic| + |potential| + elastic, as the
//      queries are floats (2^-24 = 6e-8 relative each) and the ledger reads Bullet's state and
//      particles directly, summing a particle body's potential per particle where the query
//      uses the float centre of mass (a few ulps of each coordinate).
//   chimera_soak [--steps N] [SCENE...]   default: 10000 steps, every bundled scene
// Every run goes to the end; a failed one names its first failure and counts the steps with one.
// Prints one line per scene and mode; exit status 0 when every run passed, 1 otherwise.
#include "scene.h"
#include "scene_world.h"

#include <chimera/hybrid/limits.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace chimera;
using namespace chimera::scenes;

struct Result {
  std::uint64_t steps = 0;
  double maxSpeed = 0.0;        // m/s, bodies and rope particles
  std::size_t quarantines = 0;  // bodies reported quarantined, summed over steps
  double lowest = 0.0;          // m, lowest centre of mass height above the ground plane
  std::size_t sunkSteps = 0;    // body-steps with the centre of mass below a plane
  double penetration = 0.0;     // m, deepest surface point below a static plane
  double energyFirst = 0.0, energyLast = 0.0;  // J, ledger end after the first and last step
  double stageResidual = 0.0;                  // max |sum of entries - (end - start)| / scale
  double queryResidual = 0.0;                  // max |end - query sum| / scale
  int maxBodies = 0;
  std::uint64_t failedSteps = 0;  // steps with at least one failed check
  std::string failure;            // first failure, empty when the run passed
  double seconds = 0.0;
};

bool finite(const Vec3& v) {
  return v.allFinite();
}

// Energy from the public queries; `scale` receives |kinetic| + |potential| + elastic summed.
double queryEnergy(const HybridWorld& w, double& scale) {
  const Eigen::Vector3d g = w.settings().gravity.cast<double>();
  const pbd::ParticleWorld& pw = w.particleWorld();
  double e = 0.0;
  scale = 0.0;
  std::vector<pbd::GroupHandle> bodyGroups;
  for (BodyId id : w.bodies()) {
    const double ke = w.kineticEnergy(id);
    const double pe = -double(w.mass(id)) * g.dot(w.centerOfMass(id).cast<double>());
    double el = 0.0;
    if (const pbd::GroupHandle gh = w.particleGroup(id); gh.isSet()) {
      el = pw.elasticEnergy(gh);
      bodyGroups.push_back(gh);
    }
    e += ke + pe + el;
    scale += std::abs(ke) + std::abs(pe) + el;
  }
  for (pbd::GroupHandle gh : pw.groups()) {
    if (std::find(bodyGroups.begin(), bodyGroups.end(), gh) != bodyGroups.end()) continue;
    const auto x = pw.positions(gh);
    const auto v = pw.velocities(gh);
    const auto m = pw.masses(gh);
    const auto inv = pw.inverseMasses(gh);
    double el = pw.elasticEnergy(gh);
    e += el;
    scale += el;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!(inv[i] > 0.0f)) continue;  // pinned rope ends carry no energy of their own
      const double ke = 0.5 * double(m[i]) * double(v[i].squaredNorm());
      const double pe = -double(m[i]) * g.dot(x[i].cast<double>());
      e += ke + pe;
      scale += std::abs(ke) + std::abs(pe);
    }
  }
  return e;
}

Result soak(const Scene& scene, Mode mode, std::uint64_t steps) {
  Result r;
  const auto t0 = std::chrono::steady_clock::now();
  SceneWorld sw(scene, mode);
  HybridWorld& w = sw.world();
  const pbd::ParticleWorld& pw = w.particleWorld();
  r.lowest = std::numeric_limits<double>::infinity();
  char msg[256];
  std::uint64_t lastFailedStep = 0;
  auto fail = [&](const char* what) {
    if (lastFailedStep != r.steps) ++r.failedSteps;
    lastFailedStep = r.steps;
    if (r.failure.empty()) r.failure = "step " + std::to_string(r.steps) + ": " + what;
  };
  for (std::uint64_t s = 0; s < steps; ++s) {
    const HybridStepReport& rep = sw.step();
    r.steps = s + 1;
    r.quarantines += rep.quarantined.size();
    if (!rep.quarantined.empty()) {
      std::snprintf(msg, sizeof msg, "body %u quarantined", rep.quarantined[0].index);
      fail(msg);
    }
    // Bodies: finite, above every static plane, within the world and speed limits.
    const std::vector<BodyId> ids = w.bodies();
    r.maxBodies = std::max(r.maxBodies, int(ids.size()));
    for (BodyId id : ids) {
      const Vec3 c = w.centerOfMass(id), v = w.linearVelocity(id), om = w.angularVelocity(id);
      if (!finite(c) || !finite(v) || !finite(om)) {
        std::snprintf(msg, sizeof msg, "body %u not finite", id.index);
        fail(msg);
        continue;
      }
      r.maxSpeed = std::max(r.maxSpeed, double(v.norm()));
      if (c.cwiseAbs().maxCoeff() > limits::kMaxCoordinate || v.norm() > limits::kMaxSpeed) {
        std::snprintf(msg, sizeof msg, "body %u beyond the world limits (x %g, |v| %g)", id.index,
                      double(c.cwiseAbs().maxCoeff()), double(v.norm()));
        fail(msg);
      }
      const Aabb box = w.bounds(id);
      for (const StaticDesc& p : scene.statics) {
        if (p.type != StaticDesc::Type::Plane) continue;
        const double h = double(p.normal.dot(c)) - double(p.offset);
        r.lowest = std::min(r.lowest, h);
        if (h < 0.0) ++r.sunkSteps;
        // Highest corner of the bounds along the normal: below the plane, the body is through.
        const Vec3 top = (p.normal.array() >= 0.0f).select(box.max, box.min);
        const bool through = double(p.normal.dot(top)) < double(p.offset);
        if (through || (h < 0.0 && s + 1 == steps)) {
          std::snprintf(msg, sizeof msg, "body %u lost below a plane (centre at %g m%s)", id.index,
                        h, through ? ", bounds entirely below" : ", at the end");
          fail(msg);
        }
      }
    }
    // Particles (bodies and ropes): finite.
    for (pbd::GroupHandle gh : pw.groups()) {
      for (const Vec3& x : pw.positions(gh))
        if (!finite(x)) fail("particle position not finite");
      for (const Vec3& v : pw.velocities(gh)) {
        if (!finite(v)) fail("particle velocity not finite");
        r.maxSpeed = std::max(r.maxSpeed, double(v.norm()));
      }
    }
    r.penetration = std::max(r.penetration, sw.measure().penetration);
    // The ledger.
    const EnergyLedger& l = rep.energy;
    double scale = 0.0;
    const double q = queryEnergy(w, scale);
    const double entries = l.external + l.commands + l.rigidStep + l.particleStep + l.writeBack;
    const double stageRes = std::abs(entries - (l.end - l.start)) / std::max(scale, 1e-12);
    const double queryRes = std::abs(l.end - q) / std::max(scale, 1e-12);
    r.stageResidual = std::max(r.stageResidual, stageRes);
    r.queryResidual = std::max(r.queryResidual, queryRes);
    if (!std::isfinite(l.end) || stageRes > 1e-9) {
      std::snprintf(msg, sizeof msg, "ledger entries %.9g != end - start %.9g", entries,
                    l.end - l.start);
      fail(msg);
    }
    if (queryRes > 1e-5) {
      std::snprintf(msg, sizeof msg, "ledger end %.9g J != query sum %.9g J", l.end, q);
      fail(msg);
    }
    if (s == 0) r.energyFirst = l.end;
    r.energyLast = l.end;
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t steps = 10000;
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--steps" && i + 1 < argc) {
      steps = std::strtoull(argv[++i], nullptr, 10);
      if (steps == 0) {
        std::fprintf(stderr, "chimera_soak: --steps must be a positive integer\n");
        return 2;
      }
    } else {
      names.push_back(a);
    }
  }
  if (names.empty()) names = bundledSceneNames();
  std::printf("%-6s %-9s %6s %9s %5s %9s %5s %9s %12s %12s %8s %8s %6s %7s  %s\n", "scene", "mode",
              "steps", "max|v|", "quar", "lowest", "sunk", "penetr", "E first", "E last",
              "stageRes", "queryRes", "bodies", "seconds", "result");
  int failures = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const std::string& name : names) {
    Scene scene;
    try {
      scene = loadBundledScene(name);
    } catch (const std::exception& e) {
      std::printf("%s: %s\n", name.c_str(), e.what());
      ++failures;
      continue;
    }
    for (Mode mode : kAllModes) {
      const Result r = soak(scene, mode, steps);
      failures += r.failure.empty() ? 0 : 1;
      std::printf(
          "%-6s %-9s %6llu %9.4f %5zu %9.4f %5zu %9.4f %12.6g %12.6g %8.1e %8.1e %6d %7.1f  %s\n",
          name.c_str(), toString(mode), static_cast<unsigned long long>(r.steps), r.maxSpeed,
          r.quarantines, r.lowest, r.sunkSteps, r.penetration, r.energyFirst, r.energyLast,
          r.stageResidual, r.queryResidual, r.maxBodies, r.seconds,
          r.failure.empty()
              ? "ok"
              : ("FAILED in " + std::to_string(r.failedSteps) + " steps, first " + r.failure)
                    .c_str());
      std::fflush(stdout);
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%d failed, %.0f s\n", failures, total);
  return failures == 0 ? 0 : 1;
}
