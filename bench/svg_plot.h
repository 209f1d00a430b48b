// SPDX-License-Identifier: MIT
//
// A small SVG line chart for benchmark reports: named series of (x, y) points on linear axes with
// labelled ticks. Enough to see two latency distributions or a throughput curve side by side.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace animera::bench {

struct Series {
  std::string name;
  std::string color;  // an SVG colour, e.g. "#d62728"
  std::vector<std::pair<double, double>> points;
};

struct Chart {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  // Tick labels at chosen x positions (e.g. "p50" at 0.30); empty: numeric ticks.
  std::vector<std::pair<double, std::string>> x_ticks;
};

std::string RenderSvg(const Chart& chart, int width = 720, int height = 420);

}  // namespace animera::bench
