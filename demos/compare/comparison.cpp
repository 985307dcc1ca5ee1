// runComparison: the same scene, three worlds, one loop each; the renderer is created once and
// draws each world at the same instants.
#include "comparison.h"

#include "offscreen_context.h"
#include "renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

namespace chimera::compare {
namespace {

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
      renderer->options().clusterMeshes = !options.clusterSpheres;
      renderer->options().clusterParticles = options.clusterSpheres;
    } catch (const std::exception& e) {
      c.renderNote = e.what();
      renderer.reset();
      context.reset();
    }
  } else {
    c.renderNote = "rendering disabled";
  }
  auto frameStep = [&](std::size_t k) { return int(std::lround(c.frameTimes[k] / dt)); };

  for (std::size_t r = 0; r < scenes::kAllModes.size(); ++r) {
    RunResult run;
    run.mode = scenes::kAllModes[r];
    scenes::SceneWorld world(scene, run.mode);
    run.initial = world.measure();
    run.maxParticles = run.initial.particles;
    run.maxPenetration = run.initial.penetration;
    StepProfile sum, mx;
    std::size_t nextFrame = 0;
    auto render = [&](int step) {
      while (renderer && nextFrame < c.frameTimes.size() &&
             std::min(frameStep(nextFrame), c.steps) == step) {
        renderer->draw(world, context->pixelWidth(), context->pixelHeight());
        run.frames.push_back(context->read());
        ++nextFrame;
      }
    };
    render(0);
    const auto start = std::chrono::steady_clock::now();
    for (int i = 1; i <= c.steps; ++i) {
      const HybridStepReport& rep = world.step();
      StepSample s;
      s.step = world.world().stepCount();
      s.time = world.time();
      s.profile = rep.profile;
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
  std::snprintf(line, sizeof line, "%-10s %9s %9s %9s %10s %10s %9s %8s %9s %9s %10s\n", "run",
                "mean ms", "max ms", "wall s", "E drift", "E gain J", "|dp|", "pen mm", "switches",
                "particles", "conv err");
  out += line;
  for (const RunResult& r : c.runs) {
    std::snprintf(line, sizeof line,
                  "%-10s %9.3f %9.3f %9.2f %+9.2f%% %10.4f %9.3f %8.2f %4d/%-4d %9u %10.2g\n",
                  scenes::toString(r.mode), r.meanProfile.total, r.maxProfile.total, r.wallSeconds,
                  100.0 * r.energyDrift(), r.maxEnergyGain(), r.momentumDrift(),
                  1000.0 * r.maxPenetration, r.switches, r.fractures, r.maxParticles,
                  std::max(r.conversion.maxLinearMomentum, r.conversion.maxAngularMomentum));
    out += line;
  }
  out +=
      "(switches/fractures; particles = most alive at once; conv err = worst relative momentum "
      "error of a conversion)\n";
  return out;
}

}  // namespace chimera::compare
