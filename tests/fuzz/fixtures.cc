// SPDX-License-Identifier: MIT
#include "fuzz/fixtures.h"

#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>

#include "io/formats.h"
#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "rig/joint_map.h"

namespace animera::fuzz {
namespace {

std::vector<uint8_t> Copy(const flatbuffers::FlatBufferBuilder& builder) {
  const std::span<const uint8_t> bytes = native::Bytes(builder);
  return {bytes.begin(), bytes.end()};
}

[[noreturn]] void FixtureFailed(const std::string& what) {
  std::fprintf(stderr, "fuzz fixtures: %s\n", what.c_str());
  std::abort();
}

// The automatic map from `source` onto humanik, as map text. The primed subscriptions carry it, so that
// priming an engine per input builds from a map file (cheap) instead of matching names (most of a run's
// time when it was automatic).
std::string MapOntoHumanik(const Skeleton& source) {
  const Skeleton& humanik = Builtin("humanik");
  return FormatJointMap(AutoJointMap(source, humanik), source, humanik);
}

// The skeleton a VMC decoder announces for a datagram from the primed sender.
Skeleton AnnouncedByVmc(vmc::Decoder& decoder, std::span<const uint8_t> frame) {
  struct Sink final : IngressSink {
    std::optional<Skeleton> skeleton;
    void OnPose(SourcePose&, const Datagram&) override {}
    void OnSkeleton(const SkeletonAnnouncement& a, const Datagram&) override {
      Result<Skeleton> read = a.Read("prime");
      if (read) skeleton = std::move(*read);
    }
    void OnControl(const ControlRequest&, const Datagram&) override {}
    void OnDrop(DropReason) override {}
  } sink;
  const AlignedCopy copy(frame);
  Datagram d{copy.bytes(), VmcSenderAddress(), 1, false, 0};
  decoder.Decode(d, sink);
  decoder.EndBatch(sink);
  if (!sink.skeleton) FixtureFailed("the VMC decoder announced no skeleton for the prime frame");
  return std::move(*sink.skeleton);
}

}  // namespace

const server::ServerConfig& DefaultConfig() {
  // Address validation off: a fuzzed request can never carry the token of an engine's random key, so with
  // it on every control input would stop at the token check. Off, they reach the parsers behind it (the
  // Subscription's body, the inline skeleton, the map); the check and its Challenge are unit-tested
  // (tests/engine_admission_test.cc), and the decoder's two-step verification runs either way.
  static const server::ServerConfig config = [] {
    server::ServerConfig c = server::DefaultServerConfig();
    c.validate_addresses = false;
    return c;
  }();
  return config;
}

const Skeleton& Builtin(const std::string& name) {
  static std::map<std::string, std::unique_ptr<const Skeleton>> cache;
  auto found = cache.find(name);
  if (found != cache.end()) return *found->second;
  Result<CharacterFile> file = LoadCharacter(name, SkeletonOnly());
  if (!file) FixtureFailed(file.message());
  return *cache.emplace(name, std::make_unique<const Skeleton>(std::move(file->skeleton))).first->second;
}

std::vector<uint8_t> Announcement(std::string_view stream, const Skeleton& skeleton, uint64_t session) {
  flatbuffers::FlatBufferBuilder builder;
  native::BuildSkeletonAnnouncement(builder, stream, session, skeleton);
  return Copy(builder);
}

std::vector<uint8_t> SourceFrame(std::string_view stream, uint64_t sequence, std::span<const Quat> rotations, Vec3 root,
                                 uint64_t session) {
  flatbuffers::FlatBufferBuilder builder;
  native::BuildSourceFrame(builder, {stream, sequence, session, 10, 20, root}, rotations);
  return Copy(builder);
}

std::vector<uint8_t> Subscription(const SubscriptionRequest& request) {
  flatbuffers::FlatBufferBuilder builder;
  native::BuildSubscription(builder, request);
  return Copy(builder);
}

SubscriptionRequest SubscribeTo(std::string_view stream, std::string_view character) {
  SubscriptionRequest r;
  r.stream = std::string(stream);
  r.character = std::string(character);
  r.request_id = 1;
  return r;
}

const std::vector<VmcBone>& PrimeHumanoid() {
  static const std::vector<VmcBone> bones = {
      {"Hips", Vec3(0, 0.95f, 0)},          {"Spine", Vec3(0, 0.1f, 0)},         {"Chest", Vec3(0, 0.12f, 0)},
      {"UpperChest", Vec3(0, 0.12f, 0)},    {"Neck", Vec3(0, 0.12f, 0)},         {"Head", Vec3(0, 0.1f, 0)},
      {"LeftShoulder", Vec3(-0.05f, 0.1f, 0)}, {"LeftUpperArm", Vec3(-0.1f, 0, 0)}, {"LeftLowerArm", Vec3(-0.28f, 0, 0)},
      {"LeftHand", Vec3(-0.25f, 0, 0)},     {"RightShoulder", Vec3(0.05f, 0.1f, 0)}, {"RightUpperArm", Vec3(0.1f, 0, 0)},
      {"RightLowerArm", Vec3(0.28f, 0, 0)}, {"RightHand", Vec3(0.25f, 0, 0)},    {"LeftUpperLeg", Vec3(-0.09f, -0.05f, 0)},
      {"LeftLowerLeg", Vec3(0, -0.42f, 0)}, {"LeftFoot", Vec3(0, -0.4f, 0)},     {"LeftToes", Vec3(0, -0.06f, 0.12f)},
      {"RightUpperLeg", Vec3(0.09f, -0.05f, 0)}, {"RightLowerLeg", Vec3(0, -0.42f, 0)}, {"RightFoot", Vec3(0, -0.4f, 0)},
      {"RightToes", Vec3(0, -0.06f, 0.12f)},
  };
  return bones;
}

std::vector<uint8_t> VmcFrame(std::span<const VmcBone> bones, bool root, bool apply, float time) {
  std::vector<uint8_t> buffer(8192 + bones.size() * 64);
  osc::Writer w(buffer);
  w.BeginBundle();
  const auto pose = [&](const char* address, const VmcBone& b) {
    w.BeginMessage(address, "sfffffff");
    w.AddString(b.name);
    for (float v : {b.position.x, b.position.y, b.position.z, b.rotation.x, b.rotation.y, b.rotation.z, b.rotation.w}) {
      w.AddFloat(v);
    }
    w.EndMessage();
  };
  if (root) pose("/VMC/Ext/Root/Pos", VmcBone{"root", Vec3(0.0f), kIdentityQuat});
  for (const VmcBone& b : bones) pose("/VMC/Ext/Bone/Pos", b);
  w.BeginMessage("/VMC/Ext/OK", "i");
  w.AddInt(1);
  w.EndMessage();
  w.BeginMessage("/VMC/Ext/T", "f");
  w.AddFloat(time);
  w.EndMessage();
  if (apply) {
    w.BeginMessage("/VMC/Ext/Blend/Apply", "");
    w.EndMessage();
  }
  w.EndBundle();
  if (w.overflowed()) FixtureFailed("a VMC frame overflowed its buffer");
  return {w.bytes().begin(), w.bytes().end()};
}

SubscriptionRequest PrimeSubscription(std::string_view stream, const Skeleton& source) {
  SubscriptionRequest r = SubscribeTo(stream, "humanik");
  r.retarget.joint_map = MapOntoHumanik(source);
  return r;
}

PrimedNativeEngine::PrimedNativeEngine() : driver(DefaultConfig()) {
  static const std::vector<uint8_t> announcement = Announcement(kNativeStream, Builtin("cmu"));
  static const std::vector<uint8_t> subscription = Subscription(PrimeSubscription(kNativeStream, Builtin("cmu")));
  driver.Receive(ingress, announcement, SourceAddress());
  driver.Receive(control, subscription, ClientAddress());
  if (driver.engine().output_count() != 1 || driver.builds_run() != 1) FixtureFailed("the native engine did not prime");
}

PrimedVmcEngine::PrimedVmcEngine()
    : humanoid({std::string(kVmcStream), nullptr}),
      model({std::string(kVmcModelStream), DefaultConfig().characters.at("unity")}),
      driver(DefaultConfig()) {
  static const std::vector<uint8_t> frame = VmcFrame(PrimeHumanoid());
  static const std::vector<uint8_t> humanoid_subscription = [] {
    vmc::Decoder decoder({std::string(kVmcStream), nullptr});
    return Subscription(PrimeSubscription(kVmcStream, AnnouncedByVmc(decoder, frame)));
  }();
  static const std::vector<uint8_t> model_subscription =
      Subscription(PrimeSubscription(kVmcModelStream, *DefaultConfig().characters.at("unity")));
  driver.Receive(humanoid, frame, VmcSenderAddress());
  driver.Receive(model, frame, VmcSenderAddress());
  driver.Receive(control, humanoid_subscription, ClientAddress());
  driver.Receive(control, model_subscription, ClientAddress());
  if (driver.engine().output_count() != 2 || driver.builds_run() != 2) FixtureFailed("the VMC engine did not prime");
}

}  // namespace animera::fuzz
