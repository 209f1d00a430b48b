// SPDX-License-Identifier: MIT
#include "tools/replayer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "net/udp_socket.h"
#include "protocols/osc/osc.h"
#include "tools/player.h"
#include "tools/recording.h"
#include "tools/replay_sessions.h"

namespace animera::tools {

std::string ReplayReport::Format() const {
  char text[256];
  std::snprintf(text, sizeof text, "sent %llu datagrams in %.3f s (%llu %s, %llu records selected",
                static_cast<unsigned long long>(sent), static_cast<double>(duration_ns) / 1e9,
                static_cast<unsigned long long>(passes), passes == 1 ? "pass" : "passes",
                static_cast<unsigned long long>(selected));
  std::string out = text;
  if (new_sessions > 0) out += "; " + std::to_string(new_sessions) + " with new source sessions";
  if (kept > 0) out += "; " + std::to_string(kept) + " source messages sent with their recorded session";
  out += stopped ? "), stopped; " : "); ";
  out += interval_error.Format();
  if (send_failures > 0) {
    out += "\nsend failures: " + std::to_string(send_failures) + " (first: " + first_failure + ")";
  }
  return out;
}

Result<ReplayReport> Replay(const std::string& path, const ReplayOptions& options, const std::atomic<bool>* stop) {
  const std::string where = "replay " + path + " to " + options.destination.ToString();
  if (!(options.speed > 0) || !std::isfinite(options.speed)) return MakeError(where + ": the speed must be positive");
  if (!(options.from_seconds >= 0) || !std::isfinite(options.from_seconds)) {
    return MakeError(where + ": --from must be a time of 0 s or more");
  }
  if (options.until_seconds && !(*options.until_seconds >= options.from_seconds)) {
    return MakeError(where + ": --until must not be before --from");
  }
  if (!options.destination.valid()) return MakeError(where + ": no destination address");
  Result<RecordingReader> first = RecordingReader::Open(path);
  if (!first) return first.error();
  Result<net::UdpSocket> socket = net::UdpSocket::Bind(net::Endpoint::Any(options.destination.family(), 0));
  if (!socket) return MakeError(where + ": " + socket.message());
  if (Status c = socket->Connect(options.destination); !c) return MakeError(where + ": " + c.message());

  const uint64_t from_ns = static_cast<uint64_t>(options.from_seconds * 1e9);
  const uint64_t until_ns = options.until_seconds ? static_cast<uint64_t>(*options.until_seconds * 1e9) : UINT64_MAX;
  const Pacer pacer(options.spin_ns);
  SessionRewriter sessions;
  uint64_t key = 0;
  ReplayReport report;
  std::optional<RecordingReader> reader(std::move(*first));
  uint64_t pass_start = 0, first_send = 0, last_send = 0;
  for (;;) {
    if (!reader) {
      Result<RecordingReader> again = RecordingReader::Open(path);
      if (!again) {
        report.problems.push_back(again.message());
        report.lost = true;
        break;
      }
      reader.emplace(std::move(*again));
    }
    const bool first_pass = ++report.passes == 1;
    if (!options.exact) {
      key = NewPassKey(key);
      sessions.StartPass(key);
    }
    const auto problem = [&](const std::string& message) {
      report.lost = true;
      if (first_pass) report.problems.push_back(message);
    };
    std::optional<uint64_t> file_first, selection_first;
    uint64_t count = 0, last_offset = 0;
    Record record;
    for (bool reading = true; reading;) {
      switch (reader->Next(record)) {
        case ReadResult::kRecord:
          break;
        case ReadResult::kEnd:
          reading = false;
          continue;
        case ReadResult::kTruncated:
        case ReadResult::kError:
          problem(reader->problem());
          reading = false;
          continue;
        case ReadResult::kDamaged:
          problem(reader->problem());
          problem(reader->Resync().message);
          continue;
      }
      if (!file_first) file_first = record.arrival_ns;
      const uint64_t since_first = record.arrival_ns > *file_first ? record.arrival_ns - *file_first : 0;
      if (since_first < from_ns) continue;
      if (since_first > until_ns) break;
      if (!selection_first) {
        selection_first = record.arrival_ns;
        if (first_pass) pass_start = net::MonotonicNowNs();
      }
      // Never earlier than the record before, should a clock step or a resynchronisation put one there.
      const uint64_t offset = std::max(last_offset, record.arrival_ns > *selection_first ? record.arrival_ns - *selection_first : 0);
      const uint64_t deadline =
          pass_start + static_cast<uint64_t>(std::llround(static_cast<double>(offset) / options.speed));
      // Before the wait, like the reading, so it never delays the send.
      const std::span<const uint8_t> payload = options.exact ? record.payload : sessions.Rewrite(record.payload);
      SharedKey::Tag tag;
      std::span<const uint8_t> trailer;
      if (options.key && !osc::LooksLikeOsc(payload)) tag = options.key->TagOf(payload), trailer = tag;
      uint64_t now = 0;
      if (!WaitUntilOrStop(pacer, deadline, stop, now)) {
        report.stopped = true;
        break;
      }
      const int rc = socket->Send(payload, trailer);
      now = net::MonotonicNowNs();
      report.interval_error.Record(now, deadline);
      if (rc < 0) {
        ++report.send_failures;
        if (report.first_failure.empty()) report.first_failure = "send to " + options.destination.ToString() + ": " + net::ErrnoText(rc);
      } else {
        ++report.sent;
      }
      if (first_send == 0) first_send = now;
      last_send = now;
      last_offset = offset;
      ++count;
    }
    if (first_pass) report.selected = count;
    reader.reset();
    if (report.stopped || !options.loop || count == 0) break;
    // The next pass starts one mean recorded interval after this one's last record (a second for a
    // lone record), so a looped steady stream keeps its rate.
    const uint64_t gap = count > 1 ? last_offset / (count - 1) : 1'000'000'000;
    pass_start += static_cast<uint64_t>(std::llround(static_cast<double>(last_offset + gap) / options.speed));
  }
  report.duration_ns = last_send - first_send;
  report.new_sessions = sessions.overwritten() + sessions.rebuilt();
  report.rebuilt = sessions.rebuilt();
  report.kept = sessions.kept();
  return report;
}

}  // namespace animera::tools
