#pragma once
/// The headless comparison: one scene run in each representation (all rigid, all particles,
/// hybrid) for the same simulated time, measured every step, with rendered frames at a few
/// instants. report_files.h writes the results out.

#include "image.h"
#include "scene_world.h"

#include <filesystem>
#include <functional>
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
  StepProfile profile;    ///< ms per stage.
  int switches = 0;       ///< This step.
  int fractures = 0;      ///< This step.
  int switchesSoFar = 0;  ///< Including this step.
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

/// Everything measured in one run.
struct RunResult {
  Mode mode = Mode::Rigid;
  std::vector<StepSample> timeline;
  Measures initial;                     ///< Before the first step.
  StepProfile meanProfile, maxProfile;  ///< ms per stage over all steps.
  double wallSeconds = 0.0;
  int switches = 0, toParticles = 0, toRigid = 0, fractures = 0, fragments = 0, quarantined = 0;
  std::uint32_t maxParticles = 0;
  double maxPenetration = 0.0;  ///< m.
  ConversionErrors conversion;
  /// Rendered tiles at the comparison's instants (empty when rendering is off or failed).
  std::vector<Image> frames;

  double energyDrift() const;           ///< (E_end - E_start) / |E_start| (or J when E_start = 0).
  double maxEnergyGain() const;         ///< J, max over steps of E(t) - E_start (>= 0).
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
  std::vector<RunResult> runs;     ///< In scenes::kAllModes order.
  std::string renderNote;          ///< Why there are no frames (empty when there are).
};

/// Runs the scene in every mode. Never throws for what the simulation does; throws
/// chimera::Error on bad options.
Comparison runComparison(const Scene& scene, const CompareOptions& options);

/// The table printed at the end of `chimera-demo compare`.
std::string formatTable(const Comparison& c);

}  // namespace chimera::compare
