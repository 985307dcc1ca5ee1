// drawPlot: data bounds -> nice ticks (1, 2, 5 times a power of ten) -> grid, lines, labels.
#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace chimera::compare {
namespace {

double niceStep(double range, int targetTicks) {
  const double raw = range / double(std::max(1, targetTicks));
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / p;
  return (f < 1.5 ? 1.0 : f < 3.5 ? 2.0 : f < 7.5 ? 5.0 : 10.0) * p;
}

std::string tickLabel(double v, double step) {
  char buf[32];
  if (std::abs(v) < step * 1e-6) v = 0.0;
  const double a = std::max(std::abs(v), step);
  if (a >= 1e5 || a < 1e-3)
    std::snprintf(buf, sizeof buf, "%.1e", v);
  else {
    const int decimals = std::max(0, int(std::ceil(-std::log10(step) + 1e-9)));
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  }
  return buf;
}

}  // namespace

Image drawPlot(const PlotSpec& spec) {
  Image img(std::max(200, spec.width), std::max(150, spec.height), {255, 255, 255});
  const Rgb ink = {30, 30, 30}, grid = {225, 225, 225};
  const int left = 90, right = 20, top = 40, bottom = 55;
  const int x0 = left, x1 = img.width - right, y0 = top, y1 = img.height - bottom;

  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const Series& s : spec.series)
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        xmin = std::min(xmin, s.x[i]);
        xmax = std::max(xmax, s.x[i]);
        ymin = std::min(ymin, s.y[i]);
        ymax = std::max(ymax, s.y[i]);
      }
  if (!std::isfinite(xmin)) xmin = 0, xmax = 1, ymin = 0, ymax = 1;
  if (xmax - xmin < 1e-12) xmax = xmin + 1.0;
  if (ymax - ymin < 1e-12 * std::max(1.0, std::abs(ymax))) {
    const double pad = std::max(1e-6, std::abs(ymax) * 0.05 + 0.5 * (ymax == 0.0));
    ymin -= pad;
    ymax += pad;
  }
  const double ypad = 0.05 * (ymax - ymin);
  ymin -= ypad;
  ymax += ypad;
  const double xs = niceStep(xmax - xmin, 8), ys = niceStep(ymax - ymin, 6);
  xmin = std::floor(xmin / xs + 1e-3) * xs;
  xmax = std::ceil(xmax / xs - 1e-3) * xs;
  ymin = std::floor(ymin / ys + 1e-9) * ys;
  ymax = std::ceil(ymax / ys - 1e-9) * ys;
  auto px = [&](double x) { return x0 + (x - xmin) / (xmax - xmin) * (x1 - x0); };
  auto py = [&](double y) { return y1 - (y - ymin) / (ymax - ymin) * (y1 - y0); };

  for (double t = xmin; t <= xmax + 0.5 * xs; t += xs) {
    const int x = int(std::lround(px(t)));
    img.line(x, y0, x, y1, grid);
    img.line(x, y1, x, y1 + 5, ink);
    const std::string l = tickLabel(t, xs);
    img.text(x - textWidth(l) / 2, y1 + 9, l, ink);
  }
  for (double t = ymin; t <= ymax + 0.5 * ys; t += ys) {
    const int y = int(std::lround(py(t)));
    img.line(x0, y, x1, y, grid);
    img.line(x0 - 5, y, x0, y, ink);
    const std::string l = tickLabel(t, ys);
    img.text(x0 - 9 - textWidth(l), y - 3, l, ink);
  }
  img.line(x0, y0, x0, y1, ink);
  img.line(x0, y1, x1, y1, ink);
  img.line(x1, y0, x1, y1, ink);
  img.line(x0, y0, x1, y0, ink);

  for (const Series& s : spec.series) {
    bool have = false;
    double lx = 0, ly = 0;
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        have = false;
        continue;
      }
      const double x = px(s.x[i]), y = py(s.y[i]);
      if (have) img.line(lx, ly, x, y, s.color, 2);
      lx = x, ly = y, have = true;
    }
  }

  img.text((img.width - textWidth(spec.title, 2)) / 2, 12, spec.title, ink, 2);
  img.text((x0 + x1 - textWidth(spec.xLabel)) / 2, img.height - 18, spec.xLabel, ink);
  img.text(8, 16, spec.yLabel, ink);
  // Legend, top right inside the axes.
  int widest = 0;
  for (const Series& s : spec.series) widest = std::max(widest, textWidth(s.label));
  const int lw = widest + 40, lh = int(spec.series.size()) * 14 + 8;
  const int lx0 = x1 - lw - 8, ly0 = y0 + 8;
  img.fillRect(lx0, ly0, lx0 + lw, ly0 + lh, {255, 255, 255});
  img.line(lx0, ly0, lx0 + lw, ly0, ink);
  img.line(lx0, ly0 + lh, lx0 + lw, ly0 + lh, ink);
  img.line(lx0, ly0, lx0, ly0 + lh, ink);
  img.line(lx0 + lw, ly0, lx0 + lw, ly0 + lh, ink);
  for (std::size_t i = 0; i < spec.series.size(); ++i) {
    const int y = ly0 + 8 + int(i) * 14;
    img.line(lx0 + 6, y + 3, lx0 + 28, y + 3, spec.series[i].color, 3);
    img.text(lx0 + 34, y, spec.series[i].label, ink);
  }
  return img;
}

}  // namespace chimera::compare
