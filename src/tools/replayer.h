// SPDX-License-Identifier: MIT
//
// Replay behind `animera replay`: sends a recording's datagrams again, byte for byte and in order,
// with the recorded intervals (divided by the speed), from one socket connected to the destination.
// Record r of a pass is due at the pass's start + (arrival_r - arrival_first) / speed, computed from the
// start so the timing never drifts, and waited for with a Pacer. The file is streamed (the reader's
// window only), read ahead of each wait so reading never delays a send.
//
// Each pass is a new run of the recorded sources: our SourceFrames and SkeletonAnnouncements go out with
// new sessions (tools/replay_sessions.h: a random mapping per pass, the sequences and everything else
// kept), so a server that has seen the recording, or the pass before, takes the frames as a source's
// restart instead of dropping them as stale. Every other datagram (OSC/VMC bundles, TargetFrames, acks)
// goes out byte for byte as recorded; with `exact`, every datagram does. The sender's address is new
// too (the replay's socket), so a receiver that follows senders by address (the server's VMC input)
// sees a new sender.
//
// A damaged recording is replayed as far as it can be: a damaged record is skipped by resynchronising
// on the next whole one, a truncated tail ends the pass; each is reported in `problems` and sets
// `lost`. Send failures (no one listening) are counted, not fatal.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "base/result.h"
#include "net/endpoint.h"
#include "protocols/shared_key/shared_key.h"
#include "tools/pacer.h"

namespace animera::tools {

struct ReplayOptions {
  net::Endpoint destination;
  double speed = 1;                     // > 0: intervals are divided by this
  bool loop = false;                    // play the selection again and again (until stopped)
  double from_seconds = 0;              // select records this long or more after the file's first
  std::optional<double> until_seconds = std::nullopt;  // ... and at most this long after it
  uint64_t spin_ns = 200'000;           // Pacer: spin this long before each deadline
  bool exact = false;                   // send every datagram as recorded: no new source sessions
  std::optional<SharedKey> key = std::nullopt;         // set: native datagrams leave tagged (OSC never is)
};

struct ReplayReport {
  uint64_t sent = 0;           // datagrams the socket took
  uint64_t send_failures = 0;  // datagrams it refused (counted; replay goes on)
  uint64_t passes = 0;         // times the selection was started (loop: more than one)
  uint64_t selected = 0;       // records of the first pass within --from/--until
  uint64_t duration_ns = 0;    // from the first send to the last
  uint64_t new_sessions = 0;   // source messages sent with a new session (all passes; 0 with exact)
  uint64_t rebuilt = 0;        // ... of which rebuilt, their session field being absent in the recording
  uint64_t kept = 0;           // source messages whose session could not be replaced (sent as recorded)
  bool stopped = false;        // the stop flag ended it
  bool lost = false;           // part of the recording could not be read (see problems)
  std::vector<std::string> problems;  // damage, resynchronisation and truncation messages (first pass)
  std::string first_failure;   // the first send error
  IntervalError interval_error;  // actual send intervals against the recorded ones (scaled)

  // "sent 1200 datagrams in 10.001 s (1 pass, 1200 records selected; 1200 with new source sessions);
  // interval error p50 ..." plus failures.
  std::string Format() const;
};

// Fails, naming the file, when it cannot be opened or is not a recording, for bad options, or when
// the socket cannot be set up. A recording with no record in the selection sends nothing.
Result<ReplayReport> Replay(const std::string& path, const ReplayOptions& options,
                            const std::atomic<bool>* stop = nullptr);

}  // namespace animera::tools
