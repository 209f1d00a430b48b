// SPDX-License-Identifier: MIT
#include "svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace animera::bench {
namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

// A round step giving about `count` ticks over [lo, hi].
double NiceStep(double lo, double hi, int count) {
  const double raw = (hi - lo) / count;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * magnitude >= raw) return m * magnitude;
  }
  return 10 * magnitude;
}

}  // namespace

std::string RenderSvg(const Chart& chart, int width, int height) {
  const double left = 70, right = 170, top = 40, bottom = 50;
  double x0 = 1e300, x1 = -1e300, y1 = 0;
  for (const Series& s : chart.series) {
    for (const auto& [x, y] : s.points) x0 = std::min(x0, x), x1 = std::max(x1, x), y1 = std::max(y1, y);
  }
  if (x0 >= x1) x0 = 0, x1 = 1;
  if (y1 <= 0) y1 = 1;
  const double ystep = NiceStep(0, y1, 6);
  y1 = std::ceil(y1 / ystep) * ystep;
  const double pw = width - left - right, ph = height - top - bottom;
  auto X = [&](double x) { return left + (x - x0) / (x1 - x0) * pw; };
  auto Y = [&](double y) { return top + ph - y / y1 * ph; };

  std::string svg;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" font-family=\"sans-serif\" font-size=\"12\">\n"
                "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n"
                "<text x=\"%d\" y=\"22\" font-size=\"15\" text-anchor=\"middle\">%s</text>\n",
                width, height, width / 2, Escape(chart.title).c_str());
  svg += buf;
  for (double y = 0; y <= y1 + 1e-9; y += ystep) {
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>"
                  "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%g</text>\n",
                  left, Y(y), left + pw, Y(y), left - 6, Y(y) + 4, y);
    svg += buf;
  }
  std::vector<std::pair<double, std::string>> ticks = chart.x_ticks;
  if (ticks.empty()) {
    const double step = NiceStep(x0, x1, 6);
    for (double x = std::ceil(x0 / step) * step; x <= x1 + 1e-9; x += step) {
      std::snprintf(buf, sizeof buf, "%g", x);
      ticks.emplace_back(x, buf);
    }
  }
  for (const auto& [x, label] : ticks) {
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#ddd\"/>"
                  "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n",
                  X(x), top, X(x), top + ph, X(x), top + ph + 18, Escape(label).c_str());
    svg += buf;
  }
  std::snprintf(buf, sizeof buf,
                "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" stroke=\"#333\"/>\n"
                "<text x=\"%.1f\" y=\"%d\" text-anchor=\"middle\">%s</text>\n"
                "<text x=\"16\" y=\"%.1f\" text-anchor=\"middle\" transform=\"rotate(-90 16 %.1f)\">%s</text>\n",
                left, top, pw, ph, left + pw / 2, height - 12, Escape(chart.x_label).c_str(), top + ph / 2, top + ph / 2,
                Escape(chart.y_label).c_str());
  svg += buf;
  double legend_y = top + 10;
  for (const Series& s : chart.series) {
    std::string points;
    for (const auto& [x, y] : s.points) {
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", X(x), Y(std::min(y, y1)));
      points += buf;
    }
    svg += "<polyline fill=\"none\" stroke=\"" + s.color + "\" stroke-width=\"2\" points=\"" + points + "\"/>\n";
    std::snprintf(buf, sizeof buf,
                  "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"3\"/>"
                  "<text x=\"%.1f\" y=\"%.1f\">%s</text>\n",
                  left + pw + 12, legend_y, left + pw + 32, legend_y, s.color.c_str(), left + pw + 38, legend_y + 4,
                  Escape(s.name).c_str());
    svg += buf;
    legend_y += 20;
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace animera::bench
