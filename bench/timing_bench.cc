// SPDX-License-Identifier: MIT
#include "timing_bench.h"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <random>
#include <thread>

#include "io/formats.h"
#include "protocols/native/messages.h"
#include "timing/delivery.h"
#include "timing/rotation_motion.h"
#include "net/udp_socket.h"
#include "server/server.h"
#include "tools/player.h"
#include "tools/recorder.h"
#include "tools/recording.h"
#include "protocols/registry/output_formats.h"

namespace animera::bench {
namespace {

using timing::Delivery;

constexpr int64_t kLost = INT64_MIN;
constexpr double kDriftPpm = 30;                       // the source clock runs this much fast
constexpr int64_t kSourceEpoch = 1'000'000'000'000;    // and this far from the local clock
constexpr int64_t kStart = 5'000'000'000;              // local time of the first capture frame
constexpr double kWarmupSeconds = 0.5;                 // ticks before this are not counted

double Degrees(double radians) { return radians * 180.0 / 3.14159265358979323846; }

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  const size_t rank = std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size())));
  std::nth_element(values.begin(), values.begin() + static_cast<ptrdiff_t>(rank), values.end());
  return values[rank];
}

struct Capture {
  std::string name;
  Motion motion;
  // Source frame k is capture frame 2k, captured at local time kStart + 2k * frame_time.
  size_t source_frames() const { return (motion.frame_count() + 1) / 2; }
  int64_t source_period_ns() const { return std::llround(2 * motion.frame_time * 1e9); }
  int64_t LocalCapture(size_t k) const { return kStart + std::llround(static_cast<double>(2 * k) * motion.frame_time * 1e9); }
  // The true pose at local time `local`: the full-rate capture, slerped between its frames.
  void Truth(int64_t local, std::vector<Quat>& out) const {
    const double f = std::clamp(static_cast<double>(local - kStart) * 1e-9 / motion.frame_time, 0.0,
                                static_cast<double>(motion.frame_count() - 1));
    const size_t a = std::min(static_cast<size_t>(f), motion.frame_count() - 1), b = std::min(a + 1, motion.frame_count() - 1);
    const auto fa = motion.Frame(a), fb = motion.Frame(b);
    for (size_t j = 0; j < out.size(); ++j) out[j] = timing::Slerp(fa[j], fb[j], f - static_cast<double>(a));
  }
};

int64_t SourceClock(int64_t local) { return kSourceEpoch + std::llround(static_cast<double>(local) * (1 + kDriftPpm * 1e-6)); }
int64_t LocalOfSource(int64_t source) {
  return std::llround(static_cast<double>(source - kSourceEpoch) / (1 + kDriftPpm * 1e-6));
}

// Delays (capture to arrival) of real frames, in order.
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

// `animera play` into `record --listen` on loopback for `seconds`: this machine's own jitter.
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

struct ArrivalModel {
  std::string name;
  std::string description;
};

// Local arrival time of each source frame of `capture` (kLost: never arrives).
std::vector<int64_t> Arrivals(const std::string& model, const Capture& capture, const std::vector<int64_t>& real,
                              double heavy_scale, uint32_t seed) {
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

// Arrival intervals' deviation from nominal (sequence steps times the period), in order of sequence.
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

// References, not modes: the true pose where a perfect delivery would put it, to show the least error
// the lag itself costs. kDelayed: the truth at (display instant - D); kAhead: the truth H source frames
// past the newest frame that has arrived.
enum class Ideal { kNone, kDelayed, kAhead };

struct Variant {
  std::string name;
  Delivery delivery;
  double intended_delay_frames = 0;  // D: the instant it means to show is the display instant minus this
  Ideal ideal = Ideal::kNone;
  double ideal_frames = 0;  // D or H of an ideal reference
};

std::vector<Variant> Variants() {
  std::vector<Variant> v;
  for (bool smooth : {false, true}) {
    const std::string tag = smooth ? " +smooth" : "";
    const auto add = [&](std::string name, Delivery d, double delay) {
      d.smooth = smooth;
      v.push_back({name + tag, d, delay});
    };
    add("latest", Delivery{}, 0);
    for (const char* d : {"0.25", "0.5", "1", "1.5"}) add(std::string("clock D=") + d, timing::ClockDelivery(0, std::atof(d)), std::atof(d));
    for (double h : {0.5, 1.0}) add("predict H=" + std::string(h == 0.5 ? "0.5" : "1"), timing::PredictDelivery(h), 0);
  }
  v.push_back({"ideal clock D=0.5", Delivery{}, 0.5, Ideal::kDelayed, 0.5});
  v.push_back({"ideal predict H=1", Delivery{}, 0, Ideal::kAhead, 1});
  return v;
}

struct Figures {
  std::vector<double> error_now, error_intended, steps, latency, jitter;
};

struct Row {
  std::string arrival;
  double display_hz = 0;
  std::string variant;
  double now_p50 = 0, now_p99 = 0, intended_p50 = 0, intended_p99 = 0, step_p99 = 0, jitter_p99_us = 0, latency_p50_ms = 0;
  bool clock = false, latest = false, predict_1 = false, smooth = false;
};

// Samples every variant at each display tick over one capture and arrival sequence.
void Simulate(const Capture& capture, const std::vector<int64_t>& arrival, double display_hz, double phase,
              const std::vector<Variant>& variants, double continuation_gain, std::vector<Figures>& figures) {
  const size_t joints = capture.motion.joint_count;
  timing::TimelineOptions raw_options, smooth_options;
  raw_options.continuation_gain = smooth_options.continuation_gain = continuation_gain;
  smooth_options.smooth = true;
  timing::Timeline raw(joints, raw_options), smoothed(joints, smooth_options);
  std::vector<size_t> order;
  for (size_t k = 0; k < arrival.size(); ++k) {
    if (arrival[k] != kLost) order.push_back(k);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return arrival[a] < arrival[b]; });
  std::vector<timing::DeliveryCursor> cursors(variants.size());
  std::vector<std::vector<Quat>> previous(variants.size(), std::vector<Quat>(joints));
  std::vector<Quat> out_rotations(joints), truth_now(joints), truth_intended(joints), truth_previous(joints);
  const int64_t period = capture.source_period_ns();
  const int64_t tick_ns = std::llround(1e9 / display_hz);
  const int64_t end = capture.LocalCapture(capture.source_frames() - 1) - 2 * period;
  size_t next = 0;
  bool first = true;
  int64_t newest_local = kLost;  // capture instant of the newest frame arrived
  for (int64_t t = kStart + std::llround(phase * static_cast<double>(tick_ns)); t < end; t += tick_ns) {
    while (next < order.size() && arrival[order[next]] <= t) {
      const size_t k = order[next++];
      const int64_t local = capture.LocalCapture(k);
      const timing::TimedFrame frame{1, k + 1, SourceClock(local), arrival[k], capture.motion.Frame(2 * k),
                                     capture.motion.root_positions[2 * k]};
      raw.Add(frame);
      smoothed.Add(frame);
      newest_local = std::max(newest_local, local);
    }
    const bool counted = t >= kStart + static_cast<int64_t>(kWarmupSeconds * 1e9);
    capture.Truth(t, truth_now);
    for (size_t v = 0; v < variants.size(); ++v) {
      const timing::Timeline& timeline = variants[v].delivery.smooth ? smoothed : raw;
      timing::SampledPose out{out_rotations};
      if (variants[v].ideal != Ideal::kNone) {
        if (newest_local == kLost) continue;
        const int64_t shift = std::llround(variants[v].ideal_frames * static_cast<double>(period));
        const int64_t shown = variants[v].ideal == Ideal::kDelayed ? t - shift : newest_local + shift;
        capture.Truth(shown, out_rotations);
        out.source_time_ns = SourceClock(shown);
      } else if (!timeline.Sample(variants[v].delivery, t, cursors[v], out)) {
        continue;
      }
      if (counted && !first) {
        Figures& f = figures[v];
        const int64_t intended = t - std::llround(variants[v].intended_delay_frames * static_cast<double>(period));
        capture.Truth(intended, truth_intended);
        capture.Truth(t - tick_ns, truth_previous);
        for (size_t j = 0; j < joints; ++j) {
          f.error_now.push_back(Degrees(AngleBetween(out_rotations[j], truth_now[j])));
          f.error_intended.push_back(Degrees(AngleBetween(out_rotations[j], truth_intended[j])));
          const double step = AngleBetween(out_rotations[j], previous[v][j]) - AngleBetween(truth_now[j], truth_previous[j]);
          f.steps.push_back(Degrees(std::max(step, 0.0)));
        }
        // A held pose stands for the instant asked for (its stamp) but shows the pose at the hold's
        // limit, before the oldest frame or a bound past the newest: the latency is that pose's.
        int64_t shown = out.source_time_ns;
        if (out.kind == timing::SampleKind::kHeld) {
          const int64_t bound = std::llround(raw_options.max_extrapolation_frames * timeline.period_ns());
          shown = std::clamp(shown, timeline.history().oldest().time_ns, timeline.history().newest().time_ns + bound);
        }
        f.latency.push_back(static_cast<double>(t - LocalOfSource(shown)) * 1e-6);
      }
      std::copy(out_rotations.begin(), out_rotations.end(), previous[v].begin());
    }
    first = false;
  }
}

// The server's own clock on this machine: a server in this process with a native destination on
// `delivery clock RATE`, fed by the player at the capture's source rate. Per frame sent: how far the
// interval between server_send_time_ns stamps (read right before sendmmsg) strayed from the period
// (`interval`), and the same for the arrival stamps at the destination (`arrival`, microseconds). The
// default (blocking) loop, the loop that spins on its sockets and never sleeps, and the default loop at
// real-time priority (ServeOptions::realtime_priority).
struct ClockAccuracy {
  std::vector<double> interval, arrival;
};

// The server's loops: the default, busy-polling, and the default at real-time priority 10.
enum class ClockLoop { kBlocking, kBusyPoll, kRealtime };
constexpr ClockLoop kClockLoops[] = {ClockLoop::kBlocking, ClockLoop::kBusyPoll, ClockLoop::kRealtime};
constexpr int kBenchRealtimePriority = 10;

const char* ClockLoopLabel(ClockLoop loop) {
  switch (loop) {
    case ClockLoop::kBlocking: return "";
    case ClockLoop::kBusyPoll: return " (busy-poll)";
    case ClockLoop::kRealtime: return " (real-time)";
  }
  return "";
}

// Whether this process may raise a thread to real-time priority (the server would warn and not).
bool RealtimeAllowed() {
  bool allowed = false;
  std::thread probe([&] {
    sched_param p{};
    p.sched_priority = kBenchRealtimePriority;
    allowed = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  });
  probe.join();
  return allowed;
}

Result<ClockAccuracy> MeasureServerClock(double rate_hz, double seconds, const Capture& capture, const Skeleton& skeleton,
                                         ClockLoop kind) {
  Result<net::UdpSocket> receiver = net::UdpSocket::Bind(net::Endpoint::LoopbackV4(0), {.nonblocking = false});
  if (!receiver) return receiver.error();
  server::ServerConfig config = server::DefaultServerConfig();
  config.listeners = server::ServerConfig::EphemeralListeners();
  engine::Destination destination{receiver->LocalEndpoint(), "timing", "cmu", {}, FindOutputFormat("native").value(),
                                  timing::ClockDelivery(rate_hz, 1)};
  config.destinations.push_back(destination);
  server::ServeOptions serve;
  serve.handle_signals = false;
  serve.summary = false;
  serve.busy_poll = kind == ClockLoop::kBusyPoll;
  serve.realtime_priority = kind == ClockLoop::kRealtime ? kBenchRealtimePriority : 0;
  Result<std::unique_ptr<server::Server>> started = server::Server::Start(std::move(config), serve);
  if (!started) return started.error();
  server::Server& running = **started;
  std::thread loop([&] { running.Run(); });
  std::atomic<bool> stop{false};
  tools::PlayOptions play;
  play.server = running.Bound("ingress")[0];
  play.stream = "timing";
  play.fps = 1e9 / static_cast<double>(capture.source_period_ns());
  play.loop = true;
  Result<tools::PlayReport> played = MakeError("not played");
  std::thread source([&] { played = tools::Play(skeleton, capture.motion, play, &stop); });

  const int64_t realtime_minus_monotonic = net::RealtimeMinusMonotonicNs();
  net::ReceiveBatch batch(16);
  ClockAccuracy accuracy;
  const double period = 1e3 / rate_hz * 1e3;  // microseconds
  const uint64_t warm_up = net::MonotonicNowNs() + 500'000'000, end = warm_up + static_cast<uint64_t>(seconds * 1e9);
  uint64_t last_send = 0, last_arrival = 0;
  while (net::MonotonicNowNs() < end) {
    pollfd p{receiver->fd(), POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    const int n = receiver->Receive(batch);
    for (int i = 0; i < n; ++i) {
      if (native::Inspect(batch[i].bytes).kind != native::MessageKind::kTargetFrame) continue;
      const uint64_t send = fb::GetTargetFrame(batch[i].bytes.data())->server_send_time_ns();
      const uint64_t arrival = net::ArrivalMonotonicNs(batch[i], realtime_minus_monotonic);
      if (send >= warm_up && last_send != 0) {
        accuracy.interval.push_back(std::abs(static_cast<double>(send - last_send) * 1e-3 - period));
        accuracy.arrival.push_back(std::abs(static_cast<double>(arrival - last_arrival) * 1e-3 - period));
      }
      last_send = send;
      last_arrival = arrival;
    }
  }
  stop = true;
  source.join();
  running.Stop();
  loop.join();
  if (!played) return played.error();
  if (accuracy.interval.size() < static_cast<size_t>(seconds * rate_hz / 2)) {
    return MakeError("the server's clock at " + std::to_string(rate_hz) + " Hz sent " + std::to_string(accuracy.interval.size()) +
                     " frames in " + std::to_string(seconds) + " s");
  }
  return accuracy;
}

std::string Json(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

}  // namespace

Result<std::string> RunTimingBench(const TimingBenchOptions& options) {
  std::vector<std::string> paths = options.captures;
  if (paths.empty()) {
    for (const char* name : {"01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh"}) paths.push_back(options.capture_dir + "/" + name);
    if (options.quick) paths.resize(1);
  }
  std::vector<Capture> captures;
  Skeleton first_skeleton;
  for (const std::string& path : paths) {
    Result<CharacterFile> file = LoadCharacter(path);
    if (!file) return file.error();
    if (!file->motion || file->motion->frame_count() < 200) return MakeError(path + ": needs a clip of at least 200 frames");
    if (captures.empty()) first_skeleton = file->skeleton;
    captures.push_back({std::filesystem::path(path).filename().string(), std::move(*file->motion)});
  }
  Result<std::vector<int64_t>> real = options.arrivals.empty()
                                          ? RecordRealDelays(captures[0], first_skeleton, options.quick ? 2.0 : options.record_seconds)
                                          : ReadDelays(options.arrivals);
  if (!real) return real.error();

  // The heavy-tailed model's scale: bisected until the interval p95 is 3x nominal on the first capture.
  double lo = 0, hi = 2.0 * static_cast<double>(captures[0].source_period_ns());
  for (int i = 0; i < 40; ++i) {
    const double mid = (lo + hi) / 2;
    const double ratio = IntervalP95OverNominal(Arrivals("heavy", captures[0], *real, mid, options.seed), captures[0].source_period_ns());
    (ratio < 3.0 ? lo : hi) = mid;
  }
  const double heavy_scale = (lo + hi) / 2;

  const std::vector<std::string> models = {"real", "heavy", "loss1", "loss5", "burst5"};
  const std::vector<double> displays = options.quick ? std::vector<double>{90} : std::vector<double>{60, 90, 144};
  const std::vector<Variant> variants = Variants();

  // Per loop kind (ClockLoop), per display rate; the real-time loop only where this process may raise it.
  const bool realtime = RealtimeAllowed();
  std::vector<ClockAccuracy> accuracy_of[std::size(kClockLoops)];
  for (double hz : displays) {
    for (ClockLoop kind : kClockLoops) {
      if (kind == ClockLoop::kRealtime && !realtime) continue;
      Result<ClockAccuracy> measured = MeasureServerClock(hz, options.quick ? 1.0 : options.clock_seconds, captures[0], first_skeleton, kind);
      if (!measured) return measured.error();
      accuracy_of[static_cast<size_t>(kind)].push_back(std::move(*measured));
    }
  }
  const std::vector<ClockAccuracy>& clock_accuracy = accuracy_of[static_cast<size_t>(ClockLoop::kBlocking)];

  std::vector<Row> rows;
  std::string arrivals_json;
  for (const std::string& model : models) {
    std::vector<double> jitter;
    double p95_ratio = 0, lost = 0, frames = 0;
    std::vector<std::vector<int64_t>> arrivals;
    for (size_t c = 0; c < captures.size(); ++c) {
      arrivals.push_back(Arrivals(model, captures[c], *real, heavy_scale, options.seed + static_cast<uint32_t>(c)));
      const std::vector<double> d = IntervalDeviations(arrivals.back(), captures[c].source_period_ns());
      jitter.insert(jitter.end(), d.begin(), d.end());
      std::vector<int64_t> kept;
      for (int64_t a : arrivals.back()) {
        if (a != kLost) kept.push_back(a);
      }
      p95_ratio = std::max(p95_ratio, IntervalP95OverNominal(kept, captures[c].source_period_ns()));
      lost += static_cast<double>(arrivals.back().size() - kept.size());
      frames += static_cast<double>(arrivals.back().size());
    }
    arrivals_json += std::string(arrivals_json.empty() ? "" : ",") + "\"" + model + "\":{\"interval_p95_over_nominal\":" + Json(p95_ratio) +
                     ",\"loss\":" + Json(lost / frames) + ",\"arrival_jitter_p99_us\":" + Json(Percentile(jitter, 0.99) * 1e-3) + "}";
    for (size_t d = 0; d < displays.size(); ++d) {
      std::vector<Figures> figures(variants.size());
      for (size_t c = 0; c < captures.size(); ++c) {
        Simulate(captures[c], arrivals[c], displays[d], 0.37 + 0.21 * static_cast<double>(c), variants, options.continuation_gain, figures);
      }
      for (size_t v = 0; v < variants.size(); ++v) {
        const Variant& var = variants[v];
        const Figures& f = figures[v];
        Row r;
        r.arrival = model;
        r.display_hz = displays[d];
        r.variant = var.name;
        r.now_p50 = Percentile(f.error_now, 0.5);
        r.now_p99 = Percentile(f.error_now, 0.99);
        r.intended_p50 = Percentile(f.error_intended, 0.5);
        r.intended_p99 = Percentile(f.error_intended, 0.99);
        r.step_p99 = Percentile(f.steps, 0.99);
        const bool mode = var.ideal == Ideal::kNone;
        r.clock = mode && var.delivery.mode == timing::DeliveryMode::kClock;
        r.latest = mode && var.delivery.mode == timing::DeliveryMode::kLatest;
        r.predict_1 = mode && var.delivery.mode == timing::DeliveryMode::kPredict && var.delivery.horizon_frames == 1.0;
        r.smooth = var.delivery.smooth;
        r.jitter_p99_us = !mode ? 0 : r.clock ? Percentile(clock_accuracy[d].interval, 0.99) : Percentile(jitter, 0.99) * 1e-3;
        r.latency_p50_ms = Percentile(f.latency, 0.5);
        rows.push_back(r);
      }
    }
  }

  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "captures:");
  out += line;
  for (const Capture& c : captures) out += " " + c.name + " (" + std::to_string(c.source_frames()) + " source frames)";
  std::snprintf(line, sizeof line, "\nclock modes continue past the newest frame at %.3g of its speed", options.continuation_gain);
  out += line;
  out += "\nerror: degrees per joint against the true pose at the display instant (now) and at display - D (intended)\n";
  out += "step: p99 degrees a joint turned between ticks beyond the truth; jitter: p99 output interval deviation\n\n";
  std::snprintf(line, sizeof line, "%-7s %4s %-22s %9s %9s %9s %9s %8s %10s %10s\n", "arrival", "Hz", "mode", "now p50", "now p99",
                "int p50", "int p99", "step p99", "jitter us", "latency ms");
  out += line;
  for (const Row& r : rows) {
    std::snprintf(line, sizeof line, "%-7s %4.0f %-22s %9.3f %9.3f %9.3f %9.3f %8.3f %10.1f %10.2f\n", r.arrival.c_str(), r.display_hz,
                  r.variant.c_str(), r.now_p50, r.now_p99, r.intended_p50, r.intended_p99, r.step_p99, r.jitter_p99_us, r.latency_p50_ms);
    out += line;
  }
  // The goals, judged per arrival model and display rate.
  out += "\n";
  std::string goals_json;
  bool clock_beats_latest = true, predict_beats_latest = true;
  for (const std::string& model : models) {
    for (double hz : displays) {
      double latest = 0, best_clock = 1e9, predict = 0;
      std::string best;
      for (const Row& r : rows) {
        if (r.arrival != model || r.display_hz != hz) continue;
        if (r.latest && !r.smooth) latest = r.now_p99;
        if (r.predict_1 && !r.smooth) predict = r.now_p99;
        if (r.clock && r.now_p99 < best_clock) {
          best_clock = r.now_p99;
          best = r.variant;
        }
      }
      clock_beats_latest = clock_beats_latest && best_clock < latest;
      predict_beats_latest = predict_beats_latest && predict < latest;
      std::snprintf(line, sizeof line, "%-7s %4.0f Hz: latest p99 %.3f, best clock (%s) %.3f, predict H=1 %.3f\n", model.c_str(), hz, latest,
                    best.c_str(), best_clock, predict);
      out += line;
      goals_json += std::string(goals_json.empty() ? "" : ",") + "{\"arrival\":\"" + model + "\",\"display_hz\":" + Json(hz) +
                    ",\"latest_p99\":" + Json(latest) + ",\"best_clock\":\"" + best + "\",\"best_clock_p99\":" + Json(best_clock) +
                    ",\"predict_1_p99\":" + Json(predict) + "}";
    }
  }
  std::string clock_json;
  double worst_p99[std::size(kClockLoops)] = {};
  for (size_t d = 0; d < displays.size(); ++d) {
    for (ClockLoop kind : kClockLoops) {
      const std::vector<ClockAccuracy>& measured = accuracy_of[static_cast<size_t>(kind)];
      if (measured.empty()) continue;
      const ClockAccuracy& a = measured[d];
      const double p50 = Percentile(a.interval, 0.5), p99 = Percentile(a.interval, 0.99);
      const double max = *std::max_element(a.interval.begin(), a.interval.end());
      const double arrival_p50 = Percentile(a.arrival, 0.5), arrival_p99 = Percentile(a.arrival, 0.99);
      const double over_100us = static_cast<double>(std::count_if(a.interval.begin(), a.interval.end(), [](double v) { return v > 100; })) /
                                static_cast<double>(a.interval.size());
      double& worst = worst_p99[static_cast<size_t>(kind)];
      worst = std::max(worst, p99);
      std::snprintf(line, sizeof line,
                    "server clock %3.0f Hz%s: send interval deviation p50 %.1f us, p99 %.1f us, max %.1f us, over 100 us %.1f %%; at the "
                    "receiver p50 %.1f us, p99 %.1f us; %zu intervals\n",
                    displays[d], ClockLoopLabel(kind), p50, p99, max, 100 * over_100us, arrival_p50, arrival_p99, a.interval.size());
      out += line;
      clock_json += std::string(clock_json.empty() ? "" : ",") + "{\"hz\":" + Json(displays[d]) + ",\"busy_poll\":" +
                    (kind == ClockLoop::kBusyPoll ? "true" : "false") + ",\"realtime\":" + (kind == ClockLoop::kRealtime ? "true" : "false") +
                    ",\"send_p50_us\":" + Json(p50) + ",\"send_p99_us\":" + Json(p99) +
                    ",\"send_max_us\":" + Json(max) + ",\"over_100us\":" + Json(over_100us) +
                    ",\"arrival_p50_us\":" + Json(arrival_p50) + ",\"arrival_p99_us\":" + Json(arrival_p99) +
                    ",\"intervals\":" + std::to_string(a.interval.size()) + "}";
    }
  }
  const double blocking_p99 = worst_p99[static_cast<size_t>(ClockLoop::kBlocking)];
  const double realtime_p99 = worst_p99[static_cast<size_t>(ClockLoop::kRealtime)];
  const std::string realtime_goal = !realtime ? "not measured (real-time priority not permitted)" : realtime_p99 <= 100 ? "met" : "NOT met";
  std::snprintf(line, sizeof line,
                "goals: a clock mode under latest's p99 everywhere: %s; clock p99 <= 100 us: %s (real-time loop: %s); predict H=1 under "
                "latest's p99: %s\n",
                clock_beats_latest ? "met" : "NOT met", blocking_p99 <= 100 ? "met" : "NOT met", realtime_goal.c_str(),
                predict_beats_latest ? "met" : "NOT met");
  out += line;

  std::string json = "{\"benchmark\":\"timing\",\"captures\":[";
  for (size_t c = 0; c < captures.size(); ++c) json += std::string(c ? "," : "") + "\"" + captures[c].name + "\"";
  json += "],\"real_arrivals\":\"" + (options.arrivals.empty() ? std::string("play to record --listen, loopback") : options.arrivals) + "\"";
  json += ",\"continuation_gain\":" + Json(options.continuation_gain) + ",\"heavy_scale_ms\":" + Json(heavy_scale * 1e-6) + ",\"arrivals\":{" + arrivals_json + "},\"clock\":[" + clock_json + "],\"rows\":[";
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    json += std::string(i ? "," : "") + "{\"arrival\":\"" + r.arrival + "\",\"display_hz\":" + Json(r.display_hz) + ",\"mode\":\"" +
            r.variant + "\",\"now_p50\":" + Json(r.now_p50) + ",\"now_p99\":" + Json(r.now_p99) + ",\"intended_p50\":" + Json(r.intended_p50) +
            ",\"intended_p99\":" + Json(r.intended_p99) + ",\"step_p99\":" + Json(r.step_p99) + ",\"jitter_p99_us\":" + Json(r.jitter_p99_us) +
            ",\"latency_p50_ms\":" + Json(r.latency_p50_ms) + "}";
  }
  json += "],\"goals\":{\"clock_below_latest\":" + std::string(clock_beats_latest ? "true" : "false") +
          ",\"clock_p99_within_100us\":" + std::string(blocking_p99 <= 100 ? "true" : "false") +
          ",\"realtime_clock_p99_within_100us\":" + std::string(!realtime ? "null" : realtime_p99 <= 100 ? "true" : "false") +
          ",\"predict_1_below_latest\":" + std::string(predict_beats_latest ? "true" : "false") + ",\"cases\":[" + goals_json + "]}}";
  out += "\n" + json + "\n";
  return out;
}

}  // namespace animera::bench
