#pragma once
/// The headless comparison: one scene run in each representation (all rigid, all particles,
/// hybrid) for the same simulated time, measured every step, with rendered frames at a few
/// instants. report_files.h writes the results out.

#include "image.h"
#include "scene_world.h"

#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace chimera::compare {

using scenes::Measures;
using scenes::Mode;
using scenes::Scene;

/// One row of the timeline: the world after a step.
struct StepSample {
  std::uint64_t step = 0;  ///< 1 for the first step.
  double time = 0.0;       ///< s, after the step.
  Measures measures;
  /// The step's report with its spans emptied (they die with the step): the per stage ms in
  /// report.profile, and whatever scalar the report gains later, ready for a timeline column.
  HybridStepReport report;
  int switches = 0;       ///< This step.
  int fractures = 0;      ///< This step.
  int switchesSoFar = 0;  ///< Including this step.
  /// CPU time of the step's thread, ms (CLOCK_THREAD_CPUTIME_ID around HybridWorld::step):
  /// unlike the wall-clock profile it does not count time the thread was preempted, which on a
  /// shared machine makes single steps of a few ms out of 0.03 ms ones.
  double cpuMs = 0.0;
};

/// Conversion figures over all switches and fractures of a run (relative errors are against
/// the larger of the momentum's norm and a floor of 1e-6, so a body at rest does not divide by
/// zero).
struct ConversionErrors {
  int conversions = 0;              ///< Switches + fractures.
  double maxLinearMomentum = 0.0;   ///< max |p_after - p_before| / |p_before|.
  double maxAngularMomentum = 0.0;  ///< max |L_after - L_before| / |L_before|.
  double maxEnergyGain = 0.0;       ///< J, max(0, KE_after - KE_before) over switches.
  int energyGained = 0;             ///< Switches whose report says energyGained.
  double deformationEnergy = 0.0;   ///< J, summed ConversionReport::deformationEnergy.
};

/// A rise of a series: e[to] - e[from] with from < to (rise 0, from = to = 0 when it never
/// rises).
struct Rise {
  double rise = 0.0;
  std::size_t from = 0, to = 0;
};

/// The largest rise over any window of at most `window` consecutive steps: max over
/// i < j <= i + window of e[j] - e[i] (ties: the earliest). Unlike max over t of e(t) - e(0) it
/// sees a rise that follows a drop. Throws chimera::Error when window < 1.
Rise maxRise(std::span<const double> e, int window);

/// The scene's energy scale, J: what it can turn into motion, the kinetic energy plus the
/// potential energy above the floor, KE + sum m |g| (h - h_floor), with h the height of each
/// body's centre of mass (and each rope particle) along -g and h_floor the lowest of the
/// upward-facing static planes and of every body's lowest point; at least 1 J. Unlike E itself
/// it does not depend on where the origin is, so "1 % of the scene's energy" means something.
double energyScale(const scenes::SceneWorld& w);

/// Window of RunResult::maxRise5, steps.
inline constexpr int kRiseWindow = 5;

/// Everything measured in one run.
struct RunResult {
  Mode mode = Mode::Rigid;
  std::vector<StepSample> timeline;
  Measures initial;                     ///< Before the first step.
  double energyScale = 0.0;             ///< J, energyScale() before the first step.
  StepProfile meanProfile, maxProfile;  ///< ms per stage over all steps.
  /// Whole-step time (StepProfile::total) over the run's steps, ms: median, 99th percentile
  /// (nearest rank) and largest. A game's frame budget is set by the largest.
  double stepP50Ms = 0.0, stepP99Ms = 0.0, stepMaxMs = 0.0;
  /// The same of the step's thread CPU time (StepSample::cpuMs), ms.
  double cpuP50Ms = 0.0, cpuP99Ms = 0.0, cpuMaxMs = 0.0;
  double wallSeconds = 0.0;
  int switches = 0, toParticles = 0, toRigid = 0, fractures = 0, fragments = 0, quarantined = 0;
  std::uint32_t maxParticles = 0;
  double maxPenetration = 0.0;  ///< m.
  ConversionErrors conversion;
  /// Rendered tiles at the comparison's instants (empty when rendering is off or failed).
  std::vector<Image> frames;

  double energyDrift() const;  ///< (E_end - E_start) / |E_start| (or J when E_start = 0).
  /// J, max over steps of E(t) - E_start (>= 0). Hides a rise that follows a drop: E going
  /// 707 -> 831 -> 1031 J after having dropped from 1017 J counts 14 J, not 324 J.
  double maxEnergyGain() const;
  /// Largest energy rise within kRiseWindow steps (maxRise over E(0), E(1), ...; indices are
  /// step numbers, 0 = before the first step), J.
  Rise maxRise5() const;
  double momentumDrift() const;         ///< |p_end - p_start|, kg m/s.
  double angularMomentumDrift() const;  ///< |L_end - L_start|, kg m^2/s (about the origin).
};

/// How to run a comparison.
struct CompareOptions {
  double seconds = 0.0;  ///< Simulated time, s; <= 0: the scene's own.
  bool render = true;    ///< Rendered frames (offscreen OpenGL).
  int frameCount = 4;    ///< Instants, evenly spaced from 0 to the end, >= 2.
  int tileWidth = 480, tileHeight = 360;
  /// Live clusters drawn as particle spheres instead of their skinned meshes.
  bool clusterSpheres = false;
  /// Called after every step: (run index 0..2, steps done, steps in a run).
  std::function<void(int, int, int)> progress;
};

/// A comparison: the scene, the instants it was rendered at, one RunResult per mode.
struct Comparison {
  Scene scene;
  double seconds = 0.0;
  int steps = 0;
  std::vector<double> frameTimes;  ///< s.
  /// Frames tag the bodies that switched or broke within this many steps before them (the
  /// steps between two frames, so every event is tagged once).
  int markSteps = 0;
  std::vector<RunResult> runs;  ///< In scenes::kAllModes order.
  std::string renderNote;       ///< Why there are no frames (empty when there are).
};

/// Runs the scene in every mode. Never throws for what the simulation does; throws
/// chimera::Error on bad options.
Comparison runComparison(const Scene& scene, const CompareOptions& options);

/// The table printed at the end of `chimera-demo compare`.
std::string formatTable(const Comparison& c);

}  // namespace chimera::compare
