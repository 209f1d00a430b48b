// SPDX-License-Identifier: MIT
//
// What the fuzz targets and the seed generator (make_seeds.cc) share: the configuration and skeletons
// the engines start from, the datagrams that prime them (a stream with a skeleton and a subscriber, so
// that a fuzzed frame reaches the kernel and the encoder), and builders for seed datagrams. Seeds made
// from the same fixtures match the primed state: a seed frame has the primed stream's name and joint
// count.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "math/quat.h"
#include "protocols/control.h"
#include "protocols/native/decoder.h"
#include "protocols/registry/output_formats.h"
#include "protocols/vmc/decoder.h"
#include "rig/skeleton.h"
#include "server/config.h"
#include "fuzz/engine_driver.h"

namespace animera::fuzz {

// The server's embedded defaults (the built-in characters), read once.
const server::ServerConfig& DefaultConfig();
// A built-in character's skeleton ("cmu", "humanik", "ipi", "unity"), read once.
const Skeleton& Builtin(const std::string& name);

// --- Native datagrams --------------------------------------------------------------------------------

inline constexpr std::string_view kNativeStream = "mocap";  // announced with the cmu skeleton
inline constexpr uint64_t kNativeSession = 7;

std::vector<uint8_t> Announcement(std::string_view stream, const Skeleton& skeleton, uint64_t session = kNativeSession);
std::vector<uint8_t> SourceFrame(std::string_view stream, uint64_t sequence, std::span<const Quat> rotations,
                                 Vec3 root = Vec3(0.0f), uint64_t session = kNativeSession);
std::vector<uint8_t> Subscription(const SubscriptionRequest& request);
// A subscription to `stream` onto a configured character, request id 1.
SubscriptionRequest SubscribeTo(std::string_view stream, std::string_view character);
// What the primed engines subscribe with: onto humanik, with the automatic map from `source` written out
// as a map file (building from a map is far cheaper than matching names, and engines are primed per input).
SubscriptionRequest PrimeSubscription(std::string_view stream, const Skeleton& source);

// --- VMC datagrams -----------------------------------------------------------------------------------

inline constexpr std::string_view kVmcStream = "performer";  // the normalised humanoid
inline constexpr std::string_view kVmcModelStream = "model";  // the built-in "unity" as a configured skeleton
inline constexpr uint16_t kVmcSenderPort = 39000;

struct VmcBone {
  std::string name;
  Vec3 position{0.0f};
  Quat rotation = kIdentityQuat;
};
// A humanoid of 21 bones with plausible offsets (metres, Unity space): what the primed VMC sender sends.
const std::vector<VmcBone>& PrimeHumanoid();
// One datagram: a bundle of /VMC/Ext/Root/Pos (when `root`), a /VMC/Ext/Bone/Pos per bone, /VMC/Ext/T and,
// when `apply`, /VMC/Ext/Blend/Apply.
std::vector<uint8_t> VmcFrame(std::span<const VmcBone> bones, bool root = true, bool apply = true, float time = 1.0f);

// --- Primed engines ----------------------------------------------------------------------------------

// An engine on the default configuration that has heard kNativeStream announce the cmu skeleton and a
// client subscribe to it onto humanik (PrimeSubscription; the build run and its acknowledgement sent): a frame of cmu's
// joint count from SourceAddress() now goes through the kernel and out to ClientAddress().
struct PrimedNativeEngine {
  PrimedNativeEngine();
  native::Decoder ingress{native::Port::kIngress};
  native::Decoder control{native::Port::kSubscribers, &DefaultOutputFormat()};
  EngineDriver driver;
};

// An engine on the default configuration with two VMC decoders, one per way a VMC listener reads bones:
// `humanoid` (the normalised humanoid, stream kVmcStream) and `model` (the built-in "unity" as the
// sender's own skeleton, stream kVmcModelStream). Each has heard one whole frame from the sender at
// VmcSenderAddress() and has a client subscribed onto humanik, so the next frame goes out.
struct PrimedVmcEngine {
  PrimedVmcEngine();
  vmc::Decoder humanoid;
  vmc::Decoder model;
  native::Decoder control{native::Port::kSubscribers, &DefaultOutputFormat()};
  EngineDriver driver;
};
inline net::Endpoint VmcSenderAddress() { return net::Endpoint::LoopbackV4(kVmcSenderPort); }

// One primed engine reused for the inputs that cannot change it, and one primed afresh for every other
// input. An inert input is one that both decoders drop as soon as they look at it (native: not a message
// native::Inspect verifies; VMC: not valid OSC, which a VMC decoder refuses before it looks at the
// sender): it reaches nothing in the engine but the count of datagrams and of drops, and those only a
// stats reply reports, which no inert input asks for. So every input meets an engine in the state a
// freshly primed one has, and a crash reproduces from its input alone. Priming costs far more than most
// inputs (a retarget build, an announcement, an acknowledgement), and most fuzzed datagrams are inert.
// A second passes between priming and the input, so the input's control requests start a rate-limit
// window of their own. After an input that was not inert the engine is run on to a Tick past every
// timeout of the default configuration (subscriptions expire, streams go stale and are forgotten,
// request budgets are dropped) and then discarded.
template <class Primed>
class PrimedReuse {
 public:
  // The engine for the next input, which is `inert` or not as above.
  Primed& Get(bool inert) {
    if (!inert || !primed_) {
      primed_ = std::make_unique<Primed>();
      primed_->driver.Wait(1'000'000'000ull);
    }
    inert_ = inert;
    return *primed_;
  }
  // After the input.
  void Done() {
    if (inert_) return;
    primed_->driver.Tick(61'000'000'000ull);  // stream_forget_ms is 60 s
    primed_.reset();
  }

 private:
  std::unique_ptr<Primed> primed_;
  bool inert_ = false;
};

}  // namespace animera::fuzz
