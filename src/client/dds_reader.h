// SPDX-License-Identifier: MIT
//
// A reader of the server's DDS output (protocol/pose.idl; docs/server.md, "DDS"): it joins a domain,
// finds the server's writers by DDS's own discovery, and takes each Pose sample as a plain struct. For
// tools, tests and engines that speak DDS rather than subscribing; `animera dds-listen` prints them.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "base/result.h"
#include "math/quat.h"
#include "timing/timecode.h"

namespace animera::client {

// One frame as a Pose sample carries it (the fields of protocol/pose.idl).
struct DdsPose {
  std::string stream, character;
  uint64_t sequence = 0;
  uint64_t session = 0;
  uint64_t pose_time_ns = 0;
  uint64_t capture_time_ns = 0;
  uint64_t server_receive_time_ns = 0;
  uint64_t server_send_time_ns = 0;
  uint32_t generation = 0;
  std::vector<Quat> rotations;
  Vec3 root_position{0.0f};
  int32_t root_joint = -1;
  std::optional<timing::Timecode> timecode;  // of the instant the pose shows; none without the server's `timecode`
};

struct DdsReaderOptions {
  std::string topic;
  uint32_t domain = 0;
  bool reliable = false;  // as the destination's qos; a best-effort reader also matches a reliable writer
  uint32_t history = 1;
};

class DdsReader {
 public:
  static Result<DdsReader> Open(const DdsReaderOptions& options);
  DdsReader(DdsReader&&) noexcept;
  ~DdsReader();

  // Waits up to `timeout_ns` for samples, then appends every one there is to `out`; returns how many.
  size_t Take(std::vector<DdsPose>& out, uint64_t timeout_ns);
  // How many writers of the topic this reader is matched with now (DDS discovery found them).
  uint32_t Writers() const;

 private:
  struct State;
  explicit DdsReader(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace animera::client
