// SPDX-License-Identifier: MIT
#include <cinttypes>
#include <cstdio>
#include <string>

#include "base/text_reader.h"
#include "svg_plot.h"
#include "throughput_bench.h"

namespace animera::bench {

namespace {

const char* RatioBoundName(RatioBound bound) {
  switch (bound) {
    case RatioBound::kExact: return "exact";
    case RatioBound::kAtLeast: return "at_least";
    case RatioBound::kAtMost: return "at_most";
    case RatioBound::kUnknown: return "unknown";
  }
  return "unknown";
}

const char* RatioBoundMeaning(RatioBound bound) {
  switch (bound) {
    case RatioBound::kExact: return "";
    case RatioBound::kAtLeast: return " (at least: the server side hit the load generator's limit)";
    case RatioBound::kAtMost: return " (at most: the raw side hit the load generator's limit)";
    case RatioBound::kUnknown: return " (not measurable: both sides hit the load generator's limit)";
  }
  return "";
}

}  // namespace

std::string FormatThroughputReport(const ThroughputReport& r) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "throughput benchmark: %zu joints, one server core, loss limit %.2f%%\n", r.options.joints,
                r.options.loss_limit * 100);
  out += line;
  out += "  case                               sustained frames/s   delivered/s at that rate\n";
  for (const ThroughputCase& c : r.cases) {
    double delivered = 0;
    for (const RatePoint& p : c.curve) {
      if (p.offered == c.sustained) delivered = p.delivered;
    }
    std::snprintf(line, sizeof line, "  %-34s %18.0f %22.0f%s\n", c.name.c_str(), c.sustained, delivered,
                  c.generator_limited ? "  (the load generator's limit, not the system's)" : "");
    out += line;
  }
  for (const ThroughputRatio& q : r.ratios) {
    std::snprintf(line, sizeof line, "  server / raw, 1 stream x %zu%s: %.3f%s\n", q.subscribers, q.identical ? " identical" : "",
                  q.server_over_raw, RatioBoundMeaning(q.bound));
    out += line;
  }
  std::snprintf(line, sizeof line, "  server peak RSS at %zu streams x %zu subscribers: %.1f MB\n", r.rss_streams,
                r.rss_subscribers, static_cast<double>(r.peak_rss_bytes) / (1 << 20));
  out += line;
  out += "{\"benchmark\":\"throughput\",\"joints\":" + std::to_string(r.options.joints) + ",\"cases\":[";
  for (size_t i = 0; i < r.cases.size(); ++i) {
    const ThroughputCase& c = r.cases[i];
    std::snprintf(line, sizeof line,
                  "%s{\"name\":\"%s\",\"streams\":%zu,\"subscribers\":%zu,\"sustained_fps\":%.0f,\"generator_limited\":%s,\"curve\":[",
                  i ? "," : "", c.name.c_str(), c.streams, c.subscribers, c.sustained, c.generator_limited ? "true" : "false");
    out += line;
    for (size_t k = 0; k < c.curve.size(); ++k) {
      std::snprintf(line, sizeof line, "%s{\"offered\":%.0f,\"delivered\":%.0f,\"loss\":%.5f}", k ? "," : "", c.curve[k].offered,
                    c.curve[k].delivered, c.curve[k].loss);
      out += line;
    }
    out += "]}";
  }
  out += "],\"ratios\":[";
  for (size_t i = 0; i < r.ratios.size(); ++i) {
    std::snprintf(line, sizeof line, "%s{\"subscribers\":%zu,\"identical\":%s,\"server_over_raw\":%.3f,\"bound\":\"%s\"}",
                  i ? "," : "", r.ratios[i].subscribers, r.ratios[i].identical ? "true" : "false", r.ratios[i].server_over_raw,
                  RatioBoundName(r.ratios[i].bound));
    out += line;
  }
  std::snprintf(line, sizeof line, "],\"peak_rss\":{\"streams\":%zu,\"subscribers\":%zu,\"bytes\":%" PRIu64 "}}\n",
                r.rss_streams, r.rss_subscribers, r.peak_rss_bytes);
  out += line;
  return out;
}

Status WriteThroughputSvg(const std::string& path, const ThroughputReport& r) {
  Chart chart;
  chart.title = "delivered against offered frame rate, " + std::to_string(r.options.joints) + " joints, one core";
  chart.x_label = "offered frames per second (thousands)";
  chart.y_label = "delivered frames per second (thousands)";
  const char* colors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f"};
  size_t k = 0;
  for (const ThroughputCase& c : r.cases) {
    Series s{c.name, colors[k++ % 8], {}};
    for (const RatePoint& p : c.curve) s.points.emplace_back(p.offered / 1e3, p.delivered / 1e3);
    chart.series.push_back(std::move(s));
  }
  return WriteFile(path, RenderSvg(chart, 860, 460));
}

}  // namespace animera::bench
