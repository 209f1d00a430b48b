// SPDX-License-Identifier: MIT
//
// A mocap system's software, imitated: the datagrams Xsens MVN, Rokoko Studio, the mocopi app, Motive or
// Axis Neuron would send for a capture already on that system's skeleton. `animera play --as NAME` and
// `animera bench latency --source NAME` send them, and the tests feed them to the decoders under
// protocols/. An emulator shares no code with the decoder it feeds (cmake/architecture.cmake keeps
// emulators/ apart from protocols/), so a round trip through both tests each against the other.
//
// Frame path: Encode reuses the buffers of `out` and allocates nothing once they have grown.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"
#include "math/quat.h"
#include "rig/skeleton.h"

namespace animera::emulators {

// One frame of the capture on the emulated system's skeleton.
struct Frame {
  std::span<const Quat> rotations;  // local to the parent, in the skeleton's joint order
  Vec3 root_position{0.0f};         // the root joint's local translation
  uint64_t index = 0;               // 0, 1, 2, ...: keeps counting when the capture loops
  uint64_t time_ns = 0;             // since the first frame
};

// The datagrams one call builds, in storage reused from call to call.
class Datagrams {
 public:
  void Clear() { count_ = 0; }
  // A new, empty datagram to fill; its buffer keeps the capacity an earlier call gave it.
  std::vector<uint8_t>& Add() {
    if (count_ == buffers_.size()) buffers_.emplace_back();
    std::vector<uint8_t>& b = buffers_[count_++];
    b.clear();
    return b;
  }
  size_t size() const { return count_; }
  std::span<const uint8_t> operator[](size_t i) const { return buffers_[i]; }

 private:
  std::vector<std::vector<uint8_t>> buffers_;
  size_t count_ = 0;
};

// Who the emulated system says is performing: the actor's name and, where the protocol numbers actors
// (Xsens' character id, NatNet's skeleton id, Axis Neuron's avatar index), its number.
struct Actor {
  std::string name = "Actor";
  uint32_t id = 0;
};

class Emulator {
 public:
  virtual ~Emulator() = default;
  // The datagrams that describe the skeleton (a T-pose, a definition, meta data), sent before the first
  // frame and again every announce interval, as the systems repeat them; may be none.
  virtual void Describe(Datagrams& out) = 0;
  // One frame's datagrams.
  virtual void Encode(const Frame& frame, Datagrams& out) = 0;
  // A request that came to the emulator's socket (a NatNet client asking for model definitions) and
  // the replies to send back to where it came from. Systems that only stream ignore requests.
  virtual void Answer(std::span<const uint8_t> request, Datagrams& replies) { (void)request, (void)replies; }
};

struct EmulatorKind {
  std::string_view name;         // `play --as NAME`; the listener row (protocols/registry) of the same name decodes it
  std::string_view description;  // one line, for help
  uint16_t default_port = 0;     // where the system sends by default
  std::string_view character;    // the built-in character whose skeleton the system streams (io/formats.h)
  // Fails for a skeleton the protocol cannot carry (one it does not have the joints of).
  Result<std::unique_ptr<Emulator>> (*make)(const Skeleton& character, const Actor& actor) = nullptr;
};

// Every row.
std::span<const EmulatorKind> EmulatorKinds();
// The row named `name`; the error lists the names there are.
Result<const EmulatorKind*> FindEmulator(std::string_view name);

}  // namespace animera::emulators
