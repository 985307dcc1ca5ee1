#pragma once
/// Writes a Comparison into a folder: summary.json, timeline.csv, plots (energy.png,
/// momentum.png, step_time.png, particles.png) and side-by-side frames (frame_<k>.png).

#include "comparison.h"

#include <filesystem>
#include <string>
#include <vector>

namespace chimera::compare {

/// Columns of timeline.csv, in order.
const std::vector<std::string>& timelineColumns();

/// Creates `dir` if needed and writes every file; returns their paths. Throws chimera::Error
/// naming the file that could not be written.
std::vector<std::filesystem::path> writeReport(const Comparison& c,
                                               const std::filesystem::path& dir);

}  // namespace chimera::compare
