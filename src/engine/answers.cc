// SPDX-License-Identifier: MIT
#include "engine/answers.h"

#include <algorithm>
#include <tuple>

#include "engine/outputs.h"
#include "engine/streams.h"
#include "protocols/datagram.h"

namespace animera::engine {

size_t MaxReply(const EngineConfig& config) { return kMaxDatagram - std::min(config.datagram_trailer, kMaxDatagram / 2); }

AckInfo MakeAck(std::string_view stream, uint64_t request_id, AckStatus status, std::string_view message, const Output* output,
                const EngineConfig& config) {
  AckInfo ack;
  ack.stream = std::string(stream);
  ack.request_id = request_id;
  ack.status = status;
  ack.message = std::string(message.substr(0, kMaxAckMessage));
  if (output != nullptr && output->retarget && status == AckStatus::kOk) {
    const Coverage& c = output->retarget->coverage;
    ack.mapped = static_cast<uint32_t>(c.mapped.size());
    ack.target_joint_count = static_cast<uint32_t>(c.target_joints);
    ack.source_joint_count = static_cast<uint32_t>(c.source_joints);
    ack.unmapped_targets = c.unmapped_targets;
    ack.unused_sources = c.unused_sources;
    ack.coverage_report = c.Format();
  }
  if (output != nullptr) {
    for (const Joint& j : output->spec.target->joints()) ack.target_joints.push_back(j.name);
  }
  ack.heartbeat_interval_ms = config.heartbeat_interval_ms;
  ack.expiry_ms = config.subscription_expiry_ms;
  return ack;
}

bool EncodeAck(const ControlEncoder& encoder, AckInfo ack, const EngineConfig& config, std::vector<uint8_t>& out) {
  const size_t max_reply = MaxReply(config);
  encoder.EncodeAck(ack, out);
  if (out.size() > max_reply) {
    // The report and the name lists are conveniences; the counts and the target's joint names are what
    // a client needs to read frames.
    ack.coverage_report.clear();
    ack.unmapped_targets.clear();
    ack.unused_sources.clear();
    encoder.EncodeAck(ack, out);
  }
  if (out.size() <= max_reply) return true;
  const std::string message = "the answer to this subscription is " + std::to_string(out.size()) + " bytes, more than one datagram (" +
                              std::to_string(max_reply) + "): the target has too many joints or too long joint names";
  encoder.EncodeAck(MakeAck(ack.stream, ack.request_id, AckStatus::kError, message, nullptr, config), out);
  return false;
}

void EncodeStats(const ControlEncoder& encoder, StatsInfo stats, const EngineConfig& config, std::vector<uint8_t>& out) {
  const size_t max_reply = MaxReply(config);
  encoder.EncodeStats(stats, out);
  if (out.size() <= max_reply) return;
  std::sort(stats.streams.begin(), stats.streams.end(), [](const StreamInfo& a, const StreamInfo& b) {
    return std::tie(a.subscribers, a.frames) > std::tie(b.subscribers, b.frames);
  });
  while (out.size() > max_reply && !stats.streams.empty()) {
    const size_t keep = stats.streams.size() * (max_reply - 1024) / out.size();
    stats.streams.resize(std::min(keep, stats.streams.size() - 1));
    encoder.EncodeStats(stats, out);
  }
}

StatsInfo Snapshot(uint64_t uptime_ns, const EngineStats& stats, const SendCounts& sends, const StreamTable& streams,
                   const OutputTable& outputs, size_t subscriptions) {
  StatsInfo info;
  info.uptime_ns = uptime_ns;
  info.datagrams_in = stats.datagrams_in;
  info.frames_in = stats.frames_in;
  info.frames_out = sends.frames_out;
  info.subscribers = static_cast<uint32_t>(subscriptions);
  info.outputs = static_cast<uint32_t>(outputs.size());
  info.streams_total = static_cast<uint32_t>(streams.size());
  DropCounts drops = stats.drops;
  drops[static_cast<size_t>(DropReason::kSendFailed)] += sends.frames_failed;
  for (size_t r = 1; r < drops.size(); ++r) {
    if (drops[r]) info.drops.emplace_back(std::string(DropReasonName(static_cast<DropReason>(r))), drops[r]);
  }
  auto stage = [&](const char* name, const LatencyHistogram& h) {
    info.latency.push_back({name, h.count(), h.Percentile(0.5), h.Percentile(0.9), h.Percentile(0.99), h.max()});
  };
  stage("server", sends.server);
  stage("network_in", stats.network_in);
  stage("source", stats.capture);
  streams.ForEach([&](const Stream& s) {
    uint32_t recipients = 0;
    for (const Output* o : s.outputs) recipients += static_cast<uint32_t>(o->recipients.size());
    info.streams.push_back({s.name, s.frames, s.gaps(), s.restarts(), s.stale, recipients});
  });
  return info;
}

}  // namespace animera::engine
