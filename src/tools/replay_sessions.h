// SPDX-License-Identifier: MIT
//
// New source sessions for each pass of a replay. A server follows each stream's (session, sequence)
// (protocols/sequence.h): a source recording replayed a second time into the same server carries
// sessions and sequences it has already seen, and every frame of the second pass is dropped as stale.
// So replay gives each pass new sessions, as a source does each run.
//
// The mapping. Within a pass, a recorded session s becomes Map(s) = Mix(s ^ key), where the key is
// drawn at random for the pass and Mix is a bijection of 64-bit values (the splitmix64 finaliser).
// One recorded session thus becomes one new session for the whole pass (its SkeletonAnnouncement and
// its SourceFrames keep agreeing), distinct recorded sessions stay distinct (a source that restarted
// during the recording still restarts), and two passes with different keys share no session.
//
// The datagrams. Only a SourceFrame or SkeletonAnnouncement that verifies (native::Inspect) is
// changed; every other datagram (VMC/OSC, TargetFrames, acks, subscriptions, stats, anything that does
// not verify) is returned as it is. In a changed message only the session is new: stream, sequence,
// times, rotations and skeleton are the recorded ones.
//   - Session field present: the message is copied and the field's 8 bytes overwritten. Everything
//     else is byte for byte the recording (the same size and layout; fields this build does not know
//     are kept).
//   - Session field absent (the schema's default 0, which FlatBuffers builders leave out): there are
//     no bytes to overwrite, so the message is rebuilt from its fields with native::BuildSourceFrame or
//     native::BuildSkeletonAnnouncement. The content is the same, not the bytes (an absent root
//     position is written as zero, absent axes as BVH's, and fields this build does not know are lost).
//     A skeleton that does not validate, or a rebuild that no longer fits a datagram, is sent as
//     recorded (the server rejects it either way) and counted in `kept`.
//
// Allocation. The copy buffer and the FlatBuffers builder are allocated once and reused, so rewriting
// a SourceFrame allocates nothing (a rebuild only while the builder grows to the largest frame).
// Rebuilding an announcement reads its skeleton and allocates; announcements come about once a second.
// Not thread-safe.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <flatbuffers/flatbuffers.h>

namespace animera::tools {

class SessionRewriter {
 public:
  SessionRewriter();

  // Starts a pass whose sessions are mapped under `key`.
  void StartPass(uint64_t key) { key_ = key; }
  uint64_t Map(uint64_t recorded_session) const;

  // The datagram to send in place of `recorded`: `recorded` itself, or bytes held by the rewriter until
  // the next call.
  std::span<const uint8_t> Rewrite(std::span<const uint8_t> recorded);

  uint64_t overwritten() const { return overwritten_; }  // session bytes replaced in a copy
  uint64_t rebuilt() const { return rebuilt_; }          // absent session: rebuilt from the fields
  uint64_t kept() const { return kept_; }                // a source message that had to go as recorded

 private:
  std::span<const uint8_t> Overwrite(std::span<const uint8_t> recorded, size_t at);
  std::span<const uint8_t> RebuildFrame(std::span<const uint8_t> recorded);
  std::span<const uint8_t> RebuildAnnouncement(std::span<const uint8_t> recorded);

  uint64_t key_ = 0;
  std::vector<uint8_t> copy_;  // kMaxDatagram bytes, never resized after construction
  flatbuffers::FlatBufferBuilder builder_;
  uint64_t overwritten_ = 0, rebuilt_ = 0, kept_ = 0;
};

// A key for a new pass: random, and never `previous` (so consecutive passes never share sessions).
uint64_t NewPassKey(uint64_t previous);

}  // namespace animera::tools
