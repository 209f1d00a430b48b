// SPDX-License-Identifier: MIT
//
// A mocap system's decoder (the listener row ANIMERA_FUZZ_SYSTEM names, protocols/registry): any bytes
// as one UDP datagram from a sender the decoder already follows. The decoder has heard the system's
// emulator (emulators/) describe its built-in skeleton and send one frame; then comes the input, then
// the end of the batch. The oracle is the ingress seam's contract, checked as the engine relies on it:
// an announcement reads back as a valid skeleton of at most kMaxJoints joints, every pose belongs to a
// stream this decoder announced and has exactly that skeleton's joint count, and every drop has a
// reason. A breach aborts, so the fuzzer reports it as a crash.
//
// Priming builds a skeleton, which costs far more than most inputs, and most inputs are dropped whole.
// A decoder drops a datagram without changing what it follows (the decoders' contract, which their
// tests check case by case), so after an input that ended in one drop and nothing else the primed
// decoder is used again; after any other it is made and primed afresh. Every input so meets a decoder
// in the primed state, and a crash reproduces from its input alone.
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "emulators/emulator.h"
#include "fuzz/engine_driver.h"
#include "io/formats.h"
#include "protocols/registry/listeners.h"

#ifndef ANIMERA_FUZZ_SYSTEM
#error "ANIMERA_FUZZ_SYSTEM names the listener row to fuzz"
#endif

namespace animera::fuzz {
namespace {

[[noreturn]] void Breach(const std::string& what) {
  std::fprintf(stderr, "source_fuzz (%s): %s\n", ANIMERA_FUZZ_SYSTEM, what.c_str());
  std::abort();
}

class CheckingSink final : public IngressSink {
 public:
  void OnPose(SourcePose& pose, const Datagram&) override {
    const auto it = joints_.find(std::string(pose.stream));
    if (it == joints_.end()) Breach("a pose for a stream never announced: " + std::string(pose.stream));
    if (pose.rotations.size() != it->second) Breach("a pose whose joint count is not its skeleton's");
    OnAnything();
    volatile float sum = 0;
    for (const Quat& q : pose.rotations) sum = sum + q.x + q.y + q.z + q.w;  // every rotation readable
    (void)sum;
  }
  void OnSkeleton(const SkeletonAnnouncement& a, const Datagram&) override {
    OnAnything();
    Result<Skeleton> s = a.Read("fuzz");
    if (!s) return;  // the engine drops it (kBadSkeleton)
    if (s->empty() || s->size() > kMaxJoints) Breach("an announced skeleton of " + std::to_string(s->size()) + " joints");
    joints_[std::string(a.stream)] = s->size();
  }
  void OnControl(const ControlRequest&, const Datagram&) override { Breach("a source decoder reported a control request"); }
  void OnDrop(DropReason reason) override {
    if (reason == DropReason::kNone || reason >= DropReason::kCount) Breach("a drop without a reason");
    ++drops;
  }
  void OnAnything() { ++events; }
  uint64_t drops = 0, events = 0;  // events: poses and announcements

 private:
  std::map<std::string, size_t> joints_;
};

struct Priming {
  std::vector<std::vector<uint8_t>> datagrams;
  Priming() {
    const emulators::EmulatorKind& system = *emulators::FindEmulator(ANIMERA_FUZZ_SYSTEM).value();
    const Skeleton skeleton = LoadCharacter(std::string(system.character), SkeletonOnly()).value().skeleton;
    std::unique_ptr<emulators::Emulator> emulator = system.make(skeleton, emulators::Actor{}).value();
    emulators::Datagrams out;
    emulator->Describe(out);
    std::vector<Quat> rest(skeleton.size());
    for (size_t j = 0; j < skeleton.size(); ++j) rest[j] = skeleton[j].rest_rotation;
    emulator->Encode({rest, skeleton[0].offset, 0, 0}, out);  // Describe's datagrams stay: Encode adds
    for (size_t i = 0; i < out.size(); ++i) datagrams.emplace_back(out[i].begin(), out[i].end());
  }
};

void Feed(IngressDecoder& decoder, CheckingSink& sink, std::span<const uint8_t> bytes, uint64_t now_ns) {
  const AlignedCopy copy(bytes);
  Datagram d{copy.bytes(), SourceAddress(), now_ns, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
}

}  // namespace
}  // namespace animera::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace animera;
  if (size > kMaxDatagram) return -1;  // no UDP datagram is larger
  static const fuzz::Priming priming;
  static const ListenerKind& kind = *FindListenerKind(ANIMERA_FUZZ_SYSTEM).value();
  static std::unique_ptr<IngressDecoder> decoder;
  static fuzz::CheckingSink sink;
  static uint64_t now = 1'000'000'000;
  if (!decoder) {
    decoder = kind.make(ListenerSettings{}).value();
    sink = fuzz::CheckingSink();
    for (const auto& d : priming.datagrams) fuzz::Feed(*decoder, sink, d, now += 1'000'000);
  }
  const uint64_t drops = sink.drops, events = sink.events;
  fuzz::Feed(*decoder, sink, std::span<const uint8_t>(data, size), now + 1'000'000);
  if (sink.drops != drops + 1 || sink.events != events) decoder.reset();
  return 0;
}
