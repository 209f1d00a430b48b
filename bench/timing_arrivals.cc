// SPDX-License-Identifier: MIT
#include "timing_arrivals.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <thread>

#include "protocols/native/messages.h"
#include "tools/player.h"
#include "tools/recorder.h"
#include "tools/recording.h"

namespace animera::bench::timing_model {

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  const size_t rank = std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size())));
  std::nth_element(values.begin(), values.begin() + static_cast<ptrdiff_t>(rank), values.end());
  return values[rank];
}

int64_t SourceClock(int64_t local) { return kSourceEpoch + std::llround(static_cast<double>(local) * (1 + kDriftPpm * 1e-6)); }
int64_t LocalOfSource(int64_t source) {
  return std::llround(static_cast<double>(source - kSourceEpoch) / (1 + kDriftPpm * 1e-6));
}

Result<std::vector<int64_t>> ReadDelays(const std::string& path) {
  Result<tools::RecordingReader> reader = tools::RecordingReader::Open(path);
  if (!reader) return reader.error();
  std::vector<int64_t> delays;
  tools::Record record;
  while (reader->Next(record) == tools::ReadResult::kRecord) {
    if (native::Inspect(record.payload).kind != native::MessageKind::kSourceFrame) continue;
    const auto* frame = flatbuffers::GetRoot<fb::SourceFrame>(record.payload.data());
    if (frame->capture_time_ns() == 0) continue;
    delays.push_back(static_cast<int64_t>(record.arrival_ns) - static_cast<int64_t>(frame->capture_time_ns()));
  }
  if (delays.size() < 100) return MakeError(path + ": fewer than 100 SourceFrames with capture times");
  // Another host's capture clock is not ours: keep the delays' spread and put the least at 0.1 ms.
  const int64_t least = *std::min_element(delays.begin(), delays.end());
  if (least < 0 || least > 10'000'000) {
    for (int64_t& d : delays) d = d - least + 100'000;
  }
  return delays;
}

Result<std::vector<int64_t>> RecordRealDelays(const Capture& capture, const Skeleton& skeleton, double seconds) {
  const std::string path = (std::filesystem::temp_directory_path() / ("animera-timing-" + std::to_string(::getpid()) + ".rec")).string();
  tools::RecordOptions record;
  record.path = path;
  record.listen = net::Endpoint::Parse("127.0.0.1:0").value();
  record.duration_seconds = seconds + 1;
  Result<tools::Recorder> recorder = tools::Recorder::Open(record);
  if (!recorder) return recorder.error();
  std::atomic<bool> stop{false};
  tools::RecordReport report;
  std::thread listening([&] { report = recorder->Run(&stop); });
  tools::PlayOptions play;
  play.server = recorder->local_endpoint();
  play.stream = "timing";
  play.fps = 1e9 / static_cast<double>(capture.source_period_ns());
  play.loop = true;
  play.max_frames = static_cast<uint64_t>(seconds * play.fps);
  Result<tools::PlayReport> played = tools::Play(skeleton, capture.motion, play);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  stop = true;
  listening.join();
  if (!played) return played.error();
  Result<std::vector<int64_t>> delays = ReadDelays(path);
  std::filesystem::remove(path);
  return delays;
}


std::vector<int64_t> Arrivals(const std::string& model, const Capture& capture, const std::vector<int64_t>& real,
                              double heavy_scale, uint32_t seed) {
  if (const size_t plus = model.find('+'); plus != std::string::npos) {
    const double latency_ns = std::atof(model.c_str() + plus + 1) * 1e6;
    std::vector<int64_t> arrival = Arrivals(model.substr(0, plus), capture, real, heavy_scale, seed);
    std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ull);
    std::exponential_distribution<double> jitter(10.0 / latency_ns);  // mean: a tenth of the latency
    int64_t queue = INT64_MIN;
    for (int64_t& a : arrival) {
      if (a == kLost) continue;
      queue = std::max<int64_t>(queue, a + std::llround(latency_ns + jitter(rng)));
      a = queue;
    }
    return arrival;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const size_t n = capture.source_frames();
  std::vector<int64_t> arrival(n);
  if (model == "heavy") {
    int64_t queue = 0;
    for (size_t k = 0; k < n; ++k) {
      // A stall beyond a quarter second is a dropout, not jitter: the tail is cut there.
      const double extra = std::min(heavy_scale * (std::pow(1.0 - u(rng), -1.0 / 1.5) - 1.0), 250e6);
      queue = std::max(queue, capture.LocalCapture(k) + 300'000 + static_cast<int64_t>(extra));
      arrival[k] = queue;
    }
    return arrival;
  }
  const size_t offset = static_cast<size_t>(rng() % real.size());
  for (size_t k = 0; k < n; ++k) arrival[k] = capture.LocalCapture(k) + real[(offset + k) % real.size()];
  const double loss = model == "loss1" ? 0.01 : model == "loss5" ? 0.05 : 0.0;
  for (size_t k = 0; k < n; ++k) {
    if (loss > 0 && u(rng) < loss) arrival[k] = kLost;
    if (model == "burst5" && u(rng) < 0.01) {
      for (size_t b = k; b < std::min(n, k + 5); ++b) arrival[b] = kLost;
      k += 4;
    }
  }
  return arrival;
}

std::vector<double> IntervalDeviations(const std::vector<int64_t>& arrival, int64_t period) {
  std::vector<double> deviation;
  int64_t last = kLost;
  size_t last_k = 0;
  for (size_t k = 0; k < arrival.size(); ++k) {
    if (arrival[k] == kLost) continue;
    if (last != kLost) deviation.push_back(std::abs(static_cast<double>(arrival[k] - last) - static_cast<double>((k - last_k) * period)));
    last = arrival[k];
    last_k = k;
  }
  return deviation;
}

double IntervalP95OverNominal(const std::vector<int64_t>& arrival, int64_t period) {
  std::vector<double> intervals;
  for (size_t k = 1; k < arrival.size(); ++k) intervals.push_back(static_cast<double>(arrival[k] - arrival[k - 1]));
  return Percentile(intervals, 0.95) / static_cast<double>(period);
}

}  // namespace animera::bench::timing_model
