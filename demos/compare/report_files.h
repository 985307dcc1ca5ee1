#pragma once
/// Writes a Comparison into a folder: summary.json, timeline.csv, plots (energy.png,
/// momentum.png, step_time.png, particles.png) and side-by-side frames (frame_<k>.png).

#include "comparison.h"

#include <filesystem>
#include <string>
#include <vector>

namespace chimera::compare {

/// Columns of timeline.csv, in order ("run", the mode's name, then the numeric columns).
const std::vector<std::string>& timelineColumns();

/// The value of numeric column `column` (an index into timelineColumns(), >= 1) for one
/// timeline row, as timeline.csv prints it before formatting. Throws chimera::Error naming the
/// column index when it is 0 or out of range.
double timelineValue(std::size_t column, const StepSample& s);

/// The text of summary.json (per run: steps, ms per stage, energy, ledger, momentum,
/// penetration, switches, particles, conversion errors).
std::string summaryJson(const Comparison& c);

/// Creates `dir` if needed and writes every file; returns their paths. Throws chimera::Error
/// naming the file that could not be written.
std::vector<std::filesystem::path> writeReport(const Comparison& c,
                                               const std::filesystem::path& dir);

}  // namespace chimera::compare
