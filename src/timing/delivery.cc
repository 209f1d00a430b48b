// SPDX-License-Identifier: MIT
#include "timing/delivery.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "timing/rotation_motion.h"

namespace animera::timing {
namespace {

// A number in [lo, hi] from `word`, or an error naming what it is for.
Result<double> Number(std::string_view word, std::string_view what, double lo, double hi) {
  double value = 0;
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (ec != std::errc() || end != word.data() + word.size() || !std::isfinite(value)) {
    return MakeError(std::string(what) + " must be a number, not '" + std::string(word) + "'");
  }
  if (value < lo || value > hi) {
    char range[96];
    std::snprintf(range, sizeof range, " must be from %g to %g, not %s", lo, hi, std::string(word).c_str());
    return MakeError(std::string(what) + range);
  }
  return value;
}

std::string Trim(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

void Lerp(Vec3 a, Vec3 b, double s, Vec3& out) {
  out = Vec3(glm::dvec3(a) + (glm::dvec3(b) - glm::dvec3(a)) * s);
}

}  // namespace

Delivery ClockDelivery(double rate_hz, double delay_frames) {
  Delivery d;
  d.mode = DeliveryMode::kClock;
  d.rate_hz = rate_hz;
  d.delay_frames = delay_frames;
  return d;
}

Delivery PredictDelivery(double horizon_frames) {
  Delivery d;
  d.mode = DeliveryMode::kPredict;
  d.horizon_frames = horizon_frames;
  return d;
}

Delivery PredictAutoDelivery(double display_latency_ms) {
  Delivery d;
  d.mode = DeliveryMode::kPredict;
  d.horizon_auto = true;
  d.display_latency_ms = display_latency_ms;
  return d;
}

Result<Delivery> ParseDelivery(std::span<const std::string_view> words) {
  Delivery d;
  size_t i = 0;
  // The next word as a number in [lo, hi] into `out`; `missing` is the error when there is none.
  const auto take = [&](const std::string& missing, std::string_view what, double lo, double hi, double& out) -> Status {
    if (i >= words.size()) return MakeError(missing);
    Result<double> v = Number(words[i++], what, lo, hi);
    if (!v) return v.error();
    out = *v;
    return Ok{};
  };
  const std::string_view mode = i < words.size() ? words[i++] : std::string_view();
  Status read = Ok{};
  if (mode == "latest") {
    d.mode = DeliveryMode::kLatest;
  } else if (mode == "clock") {
    d.mode = DeliveryMode::kClock;
    read = take("'clock' needs a rate in Hz (clock 90)", "the clock rate (Hz)", 1, 1000, d.rate_hz);
    if (read && i < words.size() && words[i] == "delay") {
      ++i;
      read = take("'delay' needs a number of source frames (delay 1)", "the delay (source frames)", 0, 16, d.delay_frames);
    }
    if (read && i < words.size() && words[i] == "align") {
      if (++i >= words.size() || words[i] != "realtime") return MakeError("'align' takes 'realtime' (align realtime)");
      ++i;
      d.align_realtime = true;
    }
  } else if (mode == "predict" && i < words.size() && words[i] == "auto") {
    ++i;
    d.mode = DeliveryMode::kPredict;
    d.horizon_auto = true;
    if (i < words.size() && words[i] == "display") {
      ++i;
      read = take("'display' needs the consumer's display latency in ms (display 20)", "the display latency (ms)", 0, 1000,
                  d.display_latency_ms);
    }
  } else if (mode == "predict") {
    d.mode = DeliveryMode::kPredict;
    read = take("'predict' needs a horizon in source frames (predict 1) or 'auto'", "the prediction horizon (source frames)", 0,
                16, d.horizon_frames);
  } else {
    return MakeError("a delivery is 'latest', 'clock RATE [delay FRAMES] [align realtime]', 'predict FRAMES' or 'predict auto [display MS]', not '" +
                     std::string(mode) + "'");
  }
  if (!read) return read.error();
  if (i < words.size() && words[i] == "smooth") {
    ++i;
    d.smooth = true;
    if (i < words.size()) read = take("", "the smoothing's minimum cutoff (Hz)", 0.01, 1000, d.smoothing.min_cutoff_hz);
    if (read && i < words.size()) read = take("", "the smoothing's beta", 0, 1000, d.smoothing.beta);
    if (!read) return read.error();
  }
  if (i < words.size()) return MakeError("unexpected '" + std::string(words[i]) + "' in the delivery");
  return d;
}

Result<Delivery> ParseDelivery(std::string_view text) {
  std::vector<std::string_view> words;
  size_t at = 0;
  while (at < text.size()) {
    const size_t start = text.find_first_not_of(' ', at);
    if (start == std::string_view::npos) break;
    const size_t end = std::min(text.find(' ', start), text.size());
    words.push_back(text.substr(start, end - start));
    at = end;
  }
  return ParseDelivery(words);
}

std::string FormatDelivery(const Delivery& d) {
  std::string text = d.mode == DeliveryMode::kLatest  ? "latest"
                     : d.mode == DeliveryMode::kClock ? "clock " + Trim(d.rate_hz) + " delay " + Trim(d.delay_frames)
                     : d.horizon_auto                 ? "predict auto display " + Trim(d.display_latency_ms)
                                                      : "predict " + Trim(d.horizon_frames);
  if (d.align_realtime) text += " align realtime";
  if (d.smooth) text += " smooth " + Trim(d.smoothing.min_cutoff_hz) + " " + Trim(d.smoothing.beta);
  return text;
}

uint64_t NextAlignedTick(uint64_t now_ns, uint64_t period_ns, int64_t wall_minus_local_ns) {
  const uint64_t wall = now_ns + static_cast<uint64_t>(wall_minus_local_ns);  // modulo 2^64, as the clocks wrap
  return now_ns + (period_ns - wall % period_ns);
}

Timeline::Timeline(size_t joints, TimelineOptions options)
    : options_(options),
      clock_(options.clock),
      history_(joints, options.capacity),
      filter_(joints, options.smoothing),
      scratch_(joints) {}

double Timeline::period_ns() const { return period_.valid() ? period_.period_ns() : options_.default_period_seconds * 1e9; }

bool Timeline::Add(const TimedFrame& f) {
  if (f.rotations.size() != history_.joints()) return false;
  const int64_t capture = f.capture_ns != 0 ? f.capture_ns : f.receive_ns;
  const bool had_clock = clock_.valid();
  const int64_t old_offset = clock_.offset_ns();
  if (has_session_ && f.session != session_) {
    clock_.Restart();
    period_.Restart();
    transit_.Restart();
  }
  if (clock_.Observe(capture, f.receive_ns) && had_clock) {
    // The source's clock is a new one: what is held moves onto it, keeping its local instants.
    const int64_t delta = old_offset - clock_.offset_ns();
    history_.Shift(delta);
    filter_.Shift(delta);
    shift_total_ += delta;
    ++restarts_;
  }
  if (!history_.empty() && capture <= history_.newest().time_ns) return false;
  period_.Observe(f.sequence, capture);
  transit_.Observe(f.transit_ns);
  has_session_ = true;
  session_ = f.session;
  sequence_ = f.sequence;
  if (!options_.smooth) return history_.Push(capture, f.rotations, f.root);
  std::copy(f.rotations.begin(), f.rotations.end(), scratch_.begin());
  Vec3 root = f.root;
  filter_.Filter(capture, scratch_, root);
  return history_.Push(capture, scratch_, root);
}

void Timeline::CopyFrame(const PoseView& pose, SampledPose& out) const {
  std::copy(pose.rotations.begin(), pose.rotations.end(), out.rotations.begin());
  out.root = pose.root;
  out.source_time_ns = pose.time_ns;
}

bool Timeline::SampleAt(int64_t t, int64_t max_extrapolation_ns, SampledPose& out) const {
  if (history_.empty() || out.rotations.size() != history_.joints()) return false;
  out.session = session_;
  out.sequence = sequence_;
  const size_t n = history_.size();
  const PoseView oldest = history_.oldest(), newest = history_.newest();
  // A held pose still stands for the instant asked for (docs/timing.md, Late data): the stamp says when
  // it is shown for, the kind says that it was held.
  if (t <= oldest.time_ns) {
    CopyFrame(oldest, out);
    out.source_time_ns = t;
    out.kind = t == oldest.time_ns ? SampleKind::kFrame : SampleKind::kHeld;
  } else if (t >= newest.time_ns) {
    const int64_t past = t - newest.time_ns;
    const int64_t extra = std::min(past, std::max<int64_t>(max_extrapolation_ns, 0));
    if (extra == 0 || n == 1) {
      CopyFrame(newest, out);
      out.source_time_ns = t;
      out.kind = past == 0 ? SampleKind::kFrame : SampleKind::kHeld;
    } else {
      const PoseView before = history_.at(n - 2);
      // The pose this instant is estimated to have: the motion carried on at the gain's share of its speed.
      const double s = options_.continuation_gain * static_cast<double>(extra) / static_cast<double>(newest.time_ns - before.time_ns);
      for (size_t j = 0; j < out.rotations.size(); ++j) {
        out.rotations[j] = Continue(before.rotations[j], newest.rotations[j], s, options_.max_turn_radians);
      }
      Lerp(before.root, newest.root, 1.0 + s, out.root);
      out.source_time_ns = t;
      out.kind = extra < past ? SampleKind::kHeld : SampleKind::kExtrapolated;
    }
  } else {
    size_t i = n - 2;
    while (history_.at(i).time_ns > t) --i;  // oldest.time < t: stops at 0 at the latest
    const PoseView a = history_.at(i), b = history_.at(i + 1);
    if (t == a.time_ns) {
      CopyFrame(a, out);
      out.kind = SampleKind::kFrame;
    } else {
      const double s = static_cast<double>(t - a.time_ns) / static_cast<double>(b.time_ns - a.time_ns);
      for (size_t j = 0; j < out.rotations.size(); ++j) out.rotations[j] = Slerp(a.rotations[j], b.rotations[j], s);
      Lerp(a.root, b.root, s, out.root);
      out.source_time_ns = t;
      out.kind = SampleKind::kInterpolated;
    }
  }
  out.local_time_ns = clock_.ToLocal(out.source_time_ns);
  return true;
}

bool Timeline::Predict(int64_t horizon_ns, SampledPose& out) const {
  if (history_.empty() || out.rotations.size() != history_.joints()) return false;
  out.session = session_;
  out.sequence = sequence_;
  const size_t n = history_.size();
  const PoseView newest = history_.newest();
  const int64_t horizon = std::clamp<int64_t>(horizon_ns, 0, static_cast<int64_t>(options_.max_prediction_seconds * 1e9));
  if (n == 1 || horizon == 0) {
    CopyFrame(newest, out);
    out.source_time_ns = newest.time_ns + horizon;  // the instant predicted for, as below
    out.kind = horizon == 0 ? SampleKind::kFrame : SampleKind::kHeld;
  } else {
    const PoseView before = history_.at(n - 2);
    // A velocity decaying with time constant tau carries the joint tau (1 - e^(-h/tau)) intervals' worth
    // of its speed in time h, never more than tau: a wrong guess fades instead of growing. Of that, the
    // gain's share.
    const double h = static_cast<double>(horizon);
    const double tau = options_.prediction_damping_frames * period_ns();
    const double travelled = tau > 0 ? tau * -std::expm1(-h / tau) : h;
    const double s = options_.prediction_gain * travelled / static_cast<double>(newest.time_ns - before.time_ns);
    for (size_t j = 0; j < out.rotations.size(); ++j) {
      out.rotations[j] = Continue(before.rotations[j], newest.rotations[j], s, options_.max_turn_radians);
    }
    Lerp(before.root, newest.root, 1.0 + s, out.root);
    out.source_time_ns = newest.time_ns + horizon;
    out.kind = SampleKind::kPredicted;
  }
  out.local_time_ns = clock_.ToLocal(out.source_time_ns);
  return true;
}

int64_t Timeline::AgeAt(int64_t now_ns) const {
  if (history_.empty()) return 0;
  return std::max<int64_t>(now_ns - clock_.ToLocal(history_.newest().time_ns), 0) + transit_.floor_ns();
}

bool Timeline::Sample(const Delivery& d, int64_t now_ns, DeliveryCursor& cursor, SampledPose& out) const {
  if (history_.empty()) return false;
  const double period = period_ns();
  bool sampled = false;
  switch (d.mode) {
    case DeliveryMode::kLatest:
      sampled = SampleAt(history_.newest().time_ns, 0, out);
      break;
    case DeliveryMode::kPredict:
      sampled = Predict(d.horizon_auto ? AgeAt(now_ns) + std::llround(d.display_latency_ms * 1e6)
                                       : std::llround(d.horizon_frames * period),
                        out);
      break;
    case DeliveryMode::kClock: {
      int64_t target = clock_.ToSource(now_ns - std::llround(d.delay_frames * period));
      // The instant never goes back, even when the clock estimate drops (a faster frame came).
      if (cursor.started) target = std::max(target, cursor.last_instant + shift_total_);
      sampled = SampleAt(target, std::llround(options_.max_extrapolation_frames * period), out);
      break;
    }
  }
  if (!sampled) return false;
  if (d.mode == DeliveryMode::kClock) {
    cursor.last_instant = std::max(cursor.started ? cursor.last_instant : out.source_time_ns - shift_total_,
                                   out.source_time_ns - shift_total_);
  } else {
    cursor.last_instant = out.source_time_ns - shift_total_;
  }
  cursor.started = true;
  return true;
}

}  // namespace animera::timing
