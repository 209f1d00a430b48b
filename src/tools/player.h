// SPDX-License-Identifier: MIT
//
// The BVH player behind `animera play` (and the demo): streams a capture to a server as a live source
// through client::Sender, or as an emulated mocap system would (emulators/emulator.h). The skeleton is
// announced (described) first and again about once a second (announcements travel over UDP too); frame
// k is due at start + k * period, computed from the start so the rate never drifts, waited for with a
// Pacer and stamped with its deadline as capture_time_ns. Send failures (ECONNREFUSED while no server
// listens) are counted, not fatal: UDP servers come and go.
//
// Once started, the frame loop allocates nothing (re-announcements send bytes built once) but to
// describe a refused send, and blocks only in the pacer's sleep and the non-blocking send.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "base/player_control.h"
#include "base/result.h"
#include "emulators/emulator.h"
#include "rig/motion.h"
#include "net/endpoint.h"
#include "protocols/shared_key/shared_key.h"
#include "rig/skeleton.h"
#include "tools/pacer.h"

namespace animera::tools {

struct PlayOptions {
  net::Endpoint server;   // the server's ingress address
  // Our protocol only: these servers get every announcement and frame too, as one source (one session,
  // the same sequences and capture times), so several servers can be fed the same frames.
  std::vector<net::Endpoint> also_to;
  std::string stream;     // not empty
  double fps = 0;         // > 0: this rate instead of the capture's frame time
  double speed = 1;       // > 0: the capture's frame time divided by this (ignored when fps is set)
  bool loop = false;      // after the last frame, frame 0 again (the sequence continues)
  uint64_t max_frames = 0;  // > 0: stop after this many frames (looped or not)
  double announce_interval_seconds = 1.0;
  std::optional<uint64_t> session;  // absent: random (client::SenderOptions)
  std::optional<SharedKey> key = std::nullopt;     // the server's shared key: every datagram tagged
  uint64_t spin_ns = 200'000;       // Pacer: spin this long before each deadline
  // Not null: send what this emulated system would (its own description and frames) instead of our
  // protocol; the stream name, session and key do not apply. Requests that come to the socket are
  // answered between frames.
  emulators::Emulator* emulator = nullptr;
  std::optional<net::Endpoint> bind;  // the socket's own address (default: an ephemeral port)
  // Not null: a page drives it (`view`'s timeline): which frame goes out is a tools::Playhead's, fed
  // the commands waiting before each send; the position is published after it. It then plays until
  // stopped or max_frames, paused or not, looping within its range; `loop` does not apply.
  PlayerControl* control = nullptr;
};

struct PlayReport {
  uint64_t period_ns = 0;        // the intended interval between frames
  uint64_t frames = 0;           // frames built and handed to the socket
  uint64_t frames_failed = 0;    // of those, the ones the socket refused (counted; the sequence advanced)
  uint64_t announcements = 0, announcements_failed = 0;
  uint64_t loops = 0;            // restarts from frame 0 (with a control, from the loop range's first)
  uint64_t requests = 0;         // emulated: requests that came to the socket (and were answered)
  uint64_t last_sequence = 0;
  uint64_t duration_ns = 0;      // from the first frame's send to the last's
  bool stopped = false;          // the stop flag ended it
  std::string first_failure;     // the first send error, e.g. "send to 127.0.0.1:47800: Connection refused"
  IntervalError interval_error;  // actual send intervals against period_ns

  // "sent 500 frames in 4.158 s (120.0 fps), 5 announcements; interval error p50 ..." plus a line for
  // failures when there were any.
  std::string Format() const;
};

// Streams `motion` (on `skeleton`) to options.server until the last frame (or max_frames, or forever
// with loop) or until *stop becomes true. Fails before sending anything for bad options, an empty
// motion, a motion that does not match the skeleton, or a socket that cannot be opened.
Result<PlayReport> Play(const Skeleton& skeleton, const Motion& motion, const PlayOptions& options,
                        const std::atomic<bool>* stop = nullptr);

// Pacer::WaitUntil that also returns early, with false, once *stop is true: far deadlines are slept
// towards in slices of at most 50 ms, so a stop is seen promptly without waking often. True: the
// deadline was reached (`now_ns` gets the time read then).
bool WaitUntilOrStop(const Pacer& pacer, uint64_t deadline_ns, const std::atomic<bool>* stop, uint64_t& now_ns);

// A flag SIGINT and SIGTERM set, for the commands (installed on the first call; later calls return
// the same flag).
const std::atomic<bool>* StopOnSignals();

}  // namespace animera::tools
