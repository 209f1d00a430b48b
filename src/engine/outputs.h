// SPDX-License-Identifier: MIT
//
// The output table: one output per distinct stream, character, retarget options, format and delivery,
// its retarget and encoder built off the loop, and the addresses it goes to. Subscriptions and
// destinations that ask for the same thing share one output: one build, one kernel run and one encoding
// per source frame, the same bytes sent to each address.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "contacts/contacts_pass.h"
#include "engine/engine_config.h"
#include "engine/pose_board.h"
#include "net/endpoint.h"
#include "protocols/egress.h"
#include "rig/retarget_builder.h"
#include "timing/delivery.h"

namespace animera::engine {

struct Stream;
struct Subscription;

// What one output computes: a stream's frames retargeted onto a character and encoded in a format.
struct OutputSpec {
  std::shared_ptr<const Skeleton> target;
  RetargetOptions retarget;
  const OutputFormat* format = nullptr;
  timing::Delivery delivery;  // latest: each frame as it comes; else through a timing::Timeline
};
bool SameOutput(const OutputSpec& a, const OutputSpec& b);

// An output's retarget and encoder, built off the loop: inputs copied in, Run() anywhere, the result
// read back on the loop.
struct RetargetBuild {
  uint64_t output_id = 0;
  uint32_t generation = 0;
  std::shared_ptr<const Skeleton> source;
  OutputSpec spec;
  std::string stream;
  std::string where;  // names the output in messages
  size_t slots = 1;
  uint64_t time_origin_ns = 0;
  bool timecode = false;  // the encoder lays out a timecode
  Result<Retarget> result = MakeError("not built");
  std::unique_ptr<contacts::ContactsPass> contacts;  // with contacts on
  std::unique_ptr<EgressEncoder> encoder;
  void Run();
};

struct Output {
  enum class State { kWaitingForSkeleton, kBuilding, kReady, kFailed };
  uint64_t id = 0;
  net::Endpoint requested_by;  // the host whose Subscribe made it (port 0); none for destinations
  Stream* stream = nullptr;
  OutputSpec spec;
  State state = State::kWaitingForSkeleton;
  uint32_t generation = 0;
  std::shared_ptr<const Retarget> retarget;
  std::unique_ptr<EgressEncoder> encoder;
  // With contacts on: the pass after the kernel, its state this output's; reset when the stream's
  // source restarts (its restart count then differs from the one seen).
  std::unique_ptr<contacts::ContactsPass> contacts;
  uint64_t contact_restarts = 0;
  // The encoder's slots as plain data, read once when it is installed (they never change), so the frame
  // path reaches the kernel's output and the datagrams without a call into the encoder.
  struct SlotView {
    std::span<Quat> rotations;
    std::span<const std::span<const uint8_t>> datagrams;
  };
  std::vector<SlotView> slots;
  std::string failure;  // kFailed: the build's error
  // Where each frame goes, with the address copied in so the frame path reads only this list.
  struct Recipient {
    Subscription* subscription;
    net::Endpoint address;
    uint8_t socket;
  };
  std::vector<Recipient> recipients;
  size_t next_slot = 0;
  size_t in_flight = 0;  // slots whose datagrams wait in an outbox (engine/outbox.h)
  std::shared_ptr<PoseTrack> track;  // with a pose board, once ready: the newest target pose
  std::shared_ptr<ContactTrack> contact_track;  // with a pose board and contacts on: its planted feet
  uint64_t next_observed_ns = 0;     // a clock output's frames before this are not written to the board
  // A delivery other than plain latest: the stream's frames retargeted as they come (into
  // `retargeted`) and kept on a timeline of the target's joints (made with the encoder), which is
  // sampled straight into a slot; so a frame between two is the interpolation of the retargeted frames.
  std::unique_ptr<timing::Timeline> timeline;
  timing::DeliveryCursor cursor;
  std::vector<Quat> retargeted;
  FrameStamps newest;             // of the newest frame on the timeline
  uint64_t tick_ns = 0;           // clock: the period
  uint64_t next_tick_ns = 0;      // clock: when the next frame is due; 0: at the next OnClock
  uint64_t next_tick_wall_ns = 0; // an aligned clock: that tick on the wall clock, a whole number of periods
  uint64_t next_description_ns = 0;  // when its multicast groups are next described (engine/destinations.h)

  bool live() const { return state == State::kReady && !recipients.empty(); }
};

class OutputTable {
 public:
  using BuildQueue = std::function<void(std::unique_ptr<RetargetBuild>)>;

  // `queue` receives builds and must hand each back to Install on the loop thread. `config` is the
  // engine's, read as it is at each call; `board` may be null.
  OutputTable(const EngineConfig& config, BuildQueue queue, uint64_t time_origin_ns, PoseBoard* board);
  ~OutputTable();

  // The stream's output for `spec`, made (and its build started) when there is none; `requester`, the
  // subscriber whose request made it, counts its build against its host (none for destinations).
  Output& For(Stream& stream, OutputSpec spec, const net::Endpoint& requester = {});
  void Attach(Subscription& s, Output& output);
  // An output nobody receives any more is taken out of the table at once and freed by FreeRetired,
  // after the outbox that may hold its datagrams has been flushed.
  void Detach(Subscription& s);
  void FreeRetired() { retired_.clear(); }
  // A build for the output's current stream skeleton and spec (or a wait for the skeleton).
  void StartBuild(Output& output);
  // The finished build into its output, which is returned ready or failed; null when the build is
  // stale (its output is gone, or a newer build was started).
  Output* Install(std::unique_ptr<RetargetBuild> build);

  // Why a new output for `spec`, asked for by `requester`, would pass max_output_joints or a clock
  // budget (max_clock_joint_rate, in all and for the requester's host); empty when it would not or
  // shares one.
  std::string OverBudget(const Stream& stream, const OutputSpec& spec, const net::Endpoint& requester) const;
  // max_builds_per_host reached for `host`: why; else empty.
  std::string BuildsBusy(const net::Endpoint& host) const;

  // Ready outputs with a clock delivery.
  const std::vector<Output*>& clocked() const { return clocked_; }
  size_t size() const { return outputs_.size(); }
  // Every output, in no particular order (`visit` must not add or remove outputs). Allocation-free.
  template <class Visit>
  void ForEach(Visit&& visit) {
    for (auto& [id, o] : outputs_) visit(*o);
  }
  template <class Visit>
  void ForEach(Visit&& visit) const {
    for (const auto& [id, o] : outputs_) visit(static_cast<const Output&>(*o));
  }
  // Changes observers would see (outputs ready, recipients): increases with each.
  uint64_t version() const { return version_; }

 private:
  const EngineConfig& config_;
  BuildQueue queue_;
  uint64_t time_origin_ns_;
  PoseBoard* board_;
  uint64_t next_id_ = 1;
  uint32_t next_generation_ = 1;
  std::unordered_map<uint64_t, std::unique_ptr<Output>> outputs_;
  std::vector<std::unique_ptr<Output>> retired_;
  std::vector<Output*> clocked_;
  uint64_t version_ = 0;
};

// Frame slots per output: one when only the newest frame of a batch is published, a ring when every
// frame is (several may then wait in the outbox at once).
size_t SlotsFor(const EngineConfig& config);
// What a clock output costs per second, in joints sampled and sent (EngineConfig::max_clock_joint_rate);
// 0 for any other delivery.
double ClockCost(const OutputSpec& spec);

}  // namespace animera::engine
