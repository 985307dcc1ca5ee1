// runComparison: the same scene, three worlds, one loop each; the renderer is created once and
// draws each world at the same instants.
#include "comparison.h"

#include "offscreen_context.h"
#include "renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <memory>

namespace chimera::compare {
namespace {

// CPU time of the calling thread, ms (POSIX; excludes time the thread was not running).
double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

double relative(const Eigen::Vector3d& before, const Eigen::Vector3d& after) {
  return (after - before).norm() / std::max(before.norm(), 1e-6);
}

void accumulate(StepProfile& sum, StepProfile& mx, const StepProfile& p) {
  auto each = [](StepProfile& a, const StepProfile& b, auto op) {
    a.commands = op(a.commands, b.commands);
    a.rigidStep = op(a.rigidStep, b.rigidStep);
    a.gather = op(a.gather, b.gather);
    a.particleStep = op(a.particleStep, b.particleStep);
    a.writeBack = op(a.writeBack, b.writeBack);
    a.policies = op(a.policies, b.policies);
    a.report = op(a.report, b.report);
    a.total = op(a.total, b.total);
  };
  each(sum, p, [](double a, double b) { return a + b; });
  each(mx, p, [](double a, double b) { return std::max(a, b); });
}

StepProfile scaled(StepProfile p, double k) {
  p.commands *= k;
  p.rigidStep *= k;
  p.gather *= k;
  p.particleStep *= k;
  p.writeBack *= k;
  p.policies *= k;
  p.report *= k;
  p.total *= k;
  return p;
}

}  // namespace

double RunResult::energyDrift() const {
  if (timeline.empty()) return 0.0;
  const double e0 = initial.energy(), e1 = timeline.back().measures.energy();
  return std::abs(e0) > 1e-9 ? (e1 - e0) / std::abs(e0) : e1 - e0;
}

double RunResult::maxEnergyGain() const {
  double gain = 0.0;
  for (const StepSample& s : timeline)
    gain = std::max(gain, s.measures.energy() - initial.energy());
  return gain;
}

Rise maxRise(std::span<const double> e, int window) {
  if (window < 1) throw Error("maxRise: window must be >= 1, got " + std::to_string(window));
  Rise best;
  for (std::size_t j = 1; j < e.size(); ++j) {
    const std::size_t first = j > std::size_t(window) ? j - std::size_t(window) : 0;
    for (std::size_t i = first; i < j; ++i)
      if (e[j] - e[i] > best.rise) best = {e[j] - e[i], i, j};
  }
  return best;
}

double energyScale(const scenes::SceneWorld& sw) {
  const HybridWorld& w = sw.world();
  const Vec3 g = w.settings().gravity;
  const double kinetic = sw.measure().kinetic;
  if (!(g.norm() > 0.0f)) return std::max(1.0, kinetic);
  const Vec3 up = -g.normalized();
  double floor = std::numeric_limits<double>::infinity();
  for (const scenes::StaticDesc& s : sw.scene().statics)
    if (s.type == scenes::StaticDesc::Type::Plane && s.normal.dot(up) > 0.5f)
      floor = std::min(floor, double(s.offset / s.normal.dot(up)));  // where it crosses the up axis
  for (BodyId id : w.bodies())
    floor = std::min(floor, double(scenes::lowestAlong(sw.shape(id), w.transform(id), up)));
  std::vector<std::pair<double, double>> massHeight;  // (kg, m)
  for (BodyId id : w.bodies()) massHeight.push_back({w.mass(id), up.dot(w.centerOfMass(id))});
  for (std::size_t r = 0; r < sw.ropes().size(); ++r) {
    const scenes::RopeDesc& d = sw.scene().ropes[r];
    for (const Vec3& x : w.ropePositions(sw.ropes()[r])) {
      massHeight.push_back({d.mass, up.dot(x)});
      floor = std::min(floor, double(up.dot(x) - d.radius));
    }
  }
  double potential = 0.0;
  for (const auto& [m, h] : massHeight) potential += m * double(g.norm()) * (h - floor);
  return std::max(1.0, kinetic + potential);
}

Rise RunResult::maxRise5() const {
  std::vector<double> e{initial.energy()};
  for (const StepSample& s : timeline) e.push_back(s.measures.energy());
  return maxRise(e, kRiseWindow);
}

double RunResult::momentumDrift() const {
  return timeline.empty() ? 0.0 : (timeline.back().measures.momentum - initial.momentum).norm();
}

double RunResult::angularMomentumDrift() const {
  return timeline.empty()
             ? 0.0
             : (timeline.back().measures.angularMomentum - initial.angularMomentum).norm();
}

Comparison runComparison(const Scene& scene, const CompareOptions& options) {
  if (options.frameCount < 2) throw Error("frameCount: must be >= 2");
  if (options.tileWidth < 16 || options.tileHeight < 16) throw Error("tile size: must be >= 16");
  Comparison c;
  c.scene = scene;
  c.seconds = options.seconds > 0.0 ? options.seconds : double(scene.seconds);
  const double dt = scene.settings.fixedDt;
  c.steps = std::max(1, int(std::lround(c.seconds / dt)));
  for (int k = 0; k < options.frameCount; ++k)
    c.frameTimes.push_back(c.seconds * double(k) / double(options.frameCount - 1));

  // Offscreen OpenGL; on failure the runs go on without frames and say why.
  std::unique_ptr<OffscreenContext> context;
  std::unique_ptr<Renderer> renderer;
  if (options.render) {
    try {
      context = std::make_unique<OffscreenContext>(options.tileWidth, options.tileHeight);
      renderer = std::make_unique<Renderer>();
    } catch (const std::exception& e) {
      c.renderNote = e.what();
      renderer.reset();
      context.reset();
    }
  } else {
    c.renderNote = "rendering disabled";
  }
  auto frameStep = [&](std::size_t k) { return int(std::lround(c.frameTimes[k] / dt)); };
  c.markSteps = std::max(1, frameStep(1) - frameStep(0));

  for (std::size_t r = 0; r < scenes::kAllModes.size(); ++r) {
    RunResult run;
    run.mode = scenes::kAllModes[r];
    scenes::SceneWorld world(scene, run.mode);
    run.initial = world.measure();
    run.energyScale = energyScale(world);
    run.maxParticles = run.initial.particles;
    run.maxPenetration = run.initial.penetration;
    StepProfile sum, mx;
    std::size_t nextFrame = 0;
    DrawListBuilder drawList;
    drawList.options.clusterMeshes = !options.clusterSpheres;
    drawList.options.clusterParticles = options.clusterSpheres;
    drawList.markSteps = c.markSteps;
    auto render = [&](int step) {
      while (renderer && nextFrame < c.frameTimes.size() &&
             std::min(frameStep(nextFrame), c.steps) == step) {
        const DrawList& list = drawList.build(world);
        renderer->draw(list, context->pixelWidth(), context->pixelHeight());
        run.frames.push_back(context->read());
        drawMarks(run.frames.back(), list);
        ++nextFrame;
      }
    };
    render(0);
    const auto start = std::chrono::steady_clock::now();
    for (int i = 1; i <= c.steps; ++i) {
      const double cpu0 = threadCpuMs();
      const HybridStepReport& rep = world.step();
      const double cpu1 = threadCpuMs();
      if (renderer) drawList.observe(world, rep);
      StepSample s;
      s.step = world.world().stepCount();
      s.time = world.time();
      s.report = rep;
      s.cpuMs = cpu1 - cpu0;
      s.report.switches = {};
      s.report.fractures = {};
      s.report.quarantined = {};
      s.switches = int(rep.switches.size());
      s.fractures = int(rep.fractures.size());
      run.switches += s.switches;
      s.switchesSoFar = run.switches;
      run.quarantined += int(rep.quarantined.size());
      for (const SwitchEvent& e : rep.switches) {
        (e.to == Representation::Particles ? run.toParticles : run.toRigid) += 1;
        const bridge::ConversionReport& cr = e.report;
        ConversionErrors& ce = run.conversion;
        ++ce.conversions;
        ce.maxLinearMomentum = std::max(ce.maxLinearMomentum,
                                        relative(cr.linearMomentumBefore, cr.linearMomentumAfter));
        ce.maxAngularMomentum = std::max(
            ce.maxAngularMomentum, relative(cr.angularMomentumBefore, cr.angularMomentumAfter));
        ce.maxEnergyGain =
            std::max(ce.maxEnergyGain, cr.kineticEnergyAfter - cr.kineticEnergyBefore);
        ce.energyGained += cr.energyGained ? 1 : 0;
        ce.deformationEnergy += cr.deformationEnergy;
      }
      for (const FractureEvent& f : rep.fractures) {
        ++run.fractures;
        run.fragments += int(f.fragments.size());
        ConversionErrors& ce = run.conversion;
        ++ce.conversions;
        ce.maxLinearMomentum =
            std::max(ce.maxLinearMomentum, relative(f.linearMomentumBefore, f.linearMomentumAfter));
        ce.maxAngularMomentum = std::max(ce.maxAngularMomentum,
                                         relative(f.angularMomentumBefore, f.angularMomentumAfter));
      }
      s.measures = world.measure();
      run.maxParticles = std::max(run.maxParticles, s.measures.particles);
      run.maxPenetration = std::max(run.maxPenetration, s.measures.penetration);
      accumulate(sum, mx, rep.profile);
      run.timeline.push_back(s);
      render(i);
      if (options.progress) options.progress(int(r), i, c.steps);
    }
    run.wallSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    run.meanProfile = scaled(sum, 1.0 / double(c.steps));
    run.maxProfile = mx;
    for (int clock = 0; clock < 2; ++clock) {
      std::vector<double> ms;
      ms.reserve(run.timeline.size());
      for (const StepSample& t : run.timeline)
        ms.push_back(clock == 0 ? t.report.profile.total : t.cpuMs);
      std::sort(ms.begin(), ms.end());
      // Nearest rank: the smallest value with at least q of the steps at or below it.
      auto rank = [&ms](double q) {
        return ms.empty() ? 0.0
                          : ms[std::size_t(std::max(1.0, std::ceil(q * double(ms.size())))) - 1];
      };
      (clock == 0 ? run.stepP50Ms : run.cpuP50Ms) = rank(0.5);
      (clock == 0 ? run.stepP99Ms : run.cpuP99Ms) = rank(0.99);
      (clock == 0 ? run.stepMaxMs : run.cpuMaxMs) = ms.empty() ? 0.0 : ms.back();
    }
    c.runs.push_back(std::move(run));
  }
  return c;
}

std::string formatTable(const Comparison& c) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "scene %s: %d steps of %.4g s (%.3g s simulated)\n",
                c.scene.name.c_str(), c.steps, double(c.scene.settings.fixedDt), c.seconds);
  out += line;
  std::snprintf(line, sizeof line,
                "%-10s %9s %9s %9s %9s %9s %9s %9s %10s %10s %10s %8s %6s %9s %8s %9s %9s %10s\n",
                "run", "mean ms", "p50 ms", "p99 ms", "max ms", "cpu p50", "cpu max", "wall s",
                "E drift", "E gain J", "rise5 J", "rise5 %", "@step", "|dp|", "pen mm", "switches",
                "particles", "conv err");
  out += line;
  for (const RunResult& r : c.runs) {
    const Rise rise = r.maxRise5();
    std::snprintf(
        line, sizeof line,
        "%-10s %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.2f %+9.2f%% %10.4f %10.4f %7.2f%% %6zu "
        "%9.3f %8.2f %4d/%-4d %9u %10.2g\n",
        scenes::toString(r.mode), r.meanProfile.total, r.stepP50Ms, r.stepP99Ms, r.stepMaxMs,
        r.cpuP50Ms, r.cpuMaxMs, r.wallSeconds, 100.0 * r.energyDrift(), r.maxEnergyGain(),
        rise.rise, 100.0 * rise.rise / r.energyScale, rise.to, r.momentumDrift(),
        1000.0 * r.maxPenetration, r.switches, r.fractures, r.maxParticles,
        std::max(r.conversion.maxLinearMomentum, r.conversion.maxAngularMomentum));
    out += line;
  }
  char scale[160];
  std::snprintf(scale, sizeof scale, "%.4g J", c.runs.empty() ? 0.0 : c.runs[0].energyScale);
  out += std::string(
             "(E gain = max E(t) - E(0), hides a rise after a drop; rise5 = largest rise "
             "within 5 steps, in J and in % of the scene's energy scale ") +
         scale +
         " = KE + PE above the floor, ending at @step; switches/fractures; particles = most "
         "alive at once; conv err = worst relative momentum error of a conversion)\n";
  return out;
}

}  // namespace chimera::compare
