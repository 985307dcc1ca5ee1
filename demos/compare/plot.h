#pragma once
/// Line plots drawn into an Image: axes with ticks and numbers, one line per series, a title and
/// a legend (built-in bitmap font).

#include "image.h"

#include <string>
#include <vector>

namespace chimera::compare {

/// One line of a plot.
struct Series {
  std::string label;
  Rgb color = {0, 0, 0};
  std::vector<double> x, y;  ///< Same length; non-finite points are skipped.
};

/// What to plot.
struct PlotSpec {
  std::string title, xLabel, yLabel;
  std::vector<Series> series;
  int width = 900, height = 500;  ///< Pixels, >= 200 x 150.
};

/// Draws the plot. Axis ranges cover every finite point (padded by 5%, rounded to nice ticks).
Image drawPlot(const PlotSpec& spec);

}  // namespace chimera::compare
