// SPDX-License-Identifier: MIT
#include "protocols/xsens/decoder.h"

#include <algorithm>

#include "rig/xsens_skeleton.h"

namespace animera::xsens {
namespace {

constexpr uint64_t kGolden = 0x9E3779B97F4A7C15ull;
constexpr const char* kPrefix = "xsens:";

std::string HostText(const net::Endpoint& e) {
  std::string text = e.WithPort(0).ToString();
  return text.substr(0, text.rfind(':'));
}

const char* UnitText(double units_per_meter) { return units_per_meter == 1.0 ? "m" : "cm"; }

}  // namespace

Decoder::Decoder(DecoderOptions options)
    : options_(std::move(options)), characters_(options_.max_characters, options_.character_timeout_ns) {}

std::string Decoder::Summary() const {
  std::string out;
  for (const auto& slot : characters_.slots()) {
    const Character& c = slot->state;
    out += "xsens character " + std::to_string(slot->key.id) + " from " + HostText(slot->key.host) + ": stream " + c.stream + ", " +
           std::to_string(c.samples) + " samples, " + std::to_string(c.skeleton.size()) + " segments in " +
           UnitText(c.model.units_per_meter) + ", " + (!c.posed ? "no poses" : c.model.unity ? "Unity poses" : "quaternion poses");
    if (c.time_code) out += ", time code " + std::string(c.time_code->begin(), c.time_code->end());
    out += "\n";
  }
  return out;
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  if (d.bytes.empty()) return sink.OnDrop(DropReason::kEmpty);
  Header h;
  std::span<const uint8_t> payload;
  if (const DropReason bad = ReadHeader(d.bytes, h, payload); bad != DropReason::kNone) return sink.OnDrop(bad);
  if (h.type != kPoseQuaternion && h.type != kPoseUnity && h.type != kMeta && h.type != kScale && h.type != kTimeCode) {
    return sink.OnDrop(DropReason::kXsensType);
  }
  if (options_.character && h.character != *options_.character) return sink.OnDrop(DropReason::kXsensCharacter);
  Characters::Slot* slot = CharacterFor(h, d, sink);
  if (slot == nullptr) return;
  switch (h.type) {
    case kMeta:
      return OnMeta(*slot, h, payload, d, sink);
    case kScale:
      return OnTPose(*slot, h, payload, d, sink);
    case kTimeCode: {
      std::array<char, 12> code;
      if (const DropReason bad = ReadTimeCode(payload, code); bad != DropReason::kNone) return sink.OnDrop(bad);
      slot->state.time_code = code;  // for the summary: the header's time code times the poses
      slot->state.time_code_ms = TimeCodeMilliseconds(code);
      slot->state.time_code_clock_ms = h.time_ms;
      return;
    }
    default:
      return OnPosePart(*slot, h, payload, d, sink);
  }
}

Decoder::Characters::Slot* Decoder::CharacterFor(const Header& h, const Datagram& d, IngressSink& sink) {
  bool made = false;
  Characters::Slot* slot = characters_.FindOrMake(Key{d.from.WithPort(0), h.character}, d.receive_ns, made);
  if (slot == nullptr) {
    sink.OnDrop(DropReason::kSourceSenders);
    return nullptr;
  }
  Character& c = slot->state;
  if (made) {
    c.stream = StreamName(slot->key, "");
    c.port = d.from.port();
    c.assembler = SampleAssembler(kMaxItems);
    c.read.assign(kMaxCharacterJoints, kIdentityQuat);
    c.rotations.assign(kMaxCharacterJoints, kIdentityQuat);
    c.positions.assign(kMaxCharacterJoints, Vec3(0.0f));
    if (options_.units_per_meter) {
      c.model.units_per_meter = *options_.units_per_meter;
      c.unit_judged = true;
    }
    HeaderLayout(h, c.model.layout);
    // The built-in T-pose in any unit and layout always builds.
    c.skeleton = BuildSkeleton(c.model, c.tpose, "xsens").value();
    c.version = 1;
  } else if (d.from.port() != c.port) {
    // MVN streams from a new socket: it started streaming again.
    c.port = d.from.port();
    if (c.assembler.Abandon()) sink.OnDrop(DropReason::kXsensIncomplete);
    Restart(*slot);
  }
  return slot;
}

std::string Decoder::StreamName(const Key& key, const std::string& name) const {
  const auto taken = [&](const std::string& stream) {
    for (const auto& other : characters_.slots()) {
      if (other->key.host == key.host && other->key.id != key.id && other->state.stream == stream) return true;
    }
    return false;
  };
  // Each try that is taken is another character's name, so this ends within as many tries as there are characters.
  std::string stream = kPrefix + (name.empty() ? std::to_string(key.id) : name);
  while (taken(stream)) stream += ":" + std::to_string(key.id);
  return stream;
}

void Decoder::Restart(Characters::Slot& slot) {
  slot.session = NewSession();
  slot.state.counting = false;
}

bool Decoder::Remodel(Characters::Slot& slot, const Model& model, const TPose& tpose, const Datagram& d, IngressSink& sink) {
  Character& c = slot.state;
  if (model == c.model && tpose == c.tpose) return true;
  Result<Skeleton> skeleton = BuildSkeleton(model, tpose, "xsens character " + std::to_string(slot.key.id) + " from " + d.from.ToString());
  if (!skeleton) {
    sink.OnDrop(DropReason::kBadSkeleton);
    return false;
  }
  c.model = model;
  c.tpose = tpose;
  if (*skeleton == c.skeleton) return true;
  c.skeleton = std::move(*skeleton);
  ++c.version;
  if (c.announced_version != 0) Restart(slot);  // the frames that follow are of another skeleton
  return true;
}

void Decoder::Announce(Characters::Slot& slot, const Datagram& d, IngressSink& sink) {
  Character& c = slot.state;
  const SkeletonAnnouncement a{
      c.stream, slot.session, slot.session ^ (c.version * kGolden),
      [](const void* context, const std::string&) -> Result<Skeleton> { return *static_cast<const Skeleton*>(context); },
      &c.skeleton};
  sink.OnSkeleton(a, d);
  c.announced_version = c.version;
  c.announced_ns = d.receive_ns;
}

void Decoder::OnMeta(Characters::Slot& slot, const Header& h, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink) {
  Character& c = slot.state;
  std::string_view name;
  if (const DropReason bad = ReadMetaName(payload, name); bad != DropReason::kNone) return sink.OnDrop(bad);
  if (!name.empty() && name != c.name) {
    std::string stream = StreamName(slot.key, std::string(name));
    if (stream.size() > kMaxStreamName) return sink.OnDrop(DropReason::kStreamName);
    // Another name is another stream.
    c.name = std::string(name);
    c.stream = std::move(stream);
    Restart(slot);
    c.announced_version = 0;
  }
  Model model = c.model;
  if (!c.posed) HeaderLayout(h, model.layout);
  if (!Remodel(slot, model, c.tpose, d, sink)) return;
  Announce(slot, d, sink);
}

void Decoder::OnTPose(Characters::Slot& slot, const Header& h, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink) {
  Character& c = slot.state;
  // An object's skeleton is one joint at the origin, whatever its T-pose names.
  if (c.posed && c.model.layout.object) return Announce(slot, d, sink);
  TPose tpose = c.tpose;
  if (const DropReason bad = ReadTPose(payload, tpose); bad != DropReason::kNone) return sink.OnDrop(bad);
  Model model = c.model;
  if (!c.posed) HeaderLayout(h, model.layout);
  // A T-pose tells the unit best: its body stands still at identity.
  const bool judge = !options_.units_per_meter && tpose.taken && tpose.origin != c.tpose.origin;
  if (judge) model.units_per_meter = SpineFromGlobal(tpose.origin) > kCentimetreSpine ? 100.0 : 1.0;
  if (!Remodel(slot, model, tpose, d, sink)) return;
  c.unit_judged = c.unit_judged || judge;
  Announce(slot, d, sink);
}

void Decoder::OnPosePart(Characters::Slot& slot, const Header& h, std::span<const uint8_t> payload, Datagram& d, IngressSink& sink) {
  Character& c = slot.state;
  if (payload.size() != size_t{h.items} * kPoseItemSize) return sink.OnDrop(DropReason::kXsensTruncated);
  const bool unity = h.type == kPoseUnity;
  if (c.posed && unity != c.model.unity) {
    if (d.receive_ns - c.pose_type_ns < kPoseTypeTimeout) return sink.OnDrop(DropReason::kXsensType);
    if (c.assembler.Abandon()) sink.OnDrop(DropReason::kXsensIncomplete);  // the old type's last sample
  }
  const SampleAssembler::Step step = c.assembler.Add(h, payload);
  if (step.abandoned) sink.OnDrop(DropReason::kXsensIncomplete);
  if (step.state == SampleAssembler::Step::State::kRefused) {
    return sink.OnDrop(step.overflow ? DropReason::kXsensSegments : DropReason::kXsensIncomplete);
  }
  if (step.state == SampleAssembler::Step::State::kComplete) OnSample(slot, step, d, sink);
}

void Decoder::OnSample(Characters::Slot& slot, const SampleAssembler::Step& sample, Datagram& d, IngressSink& sink) {
  Character& c = slot.state;
  const Header& h = sample.first;
  const bool unity = h.type == kPoseUnity;
  Layout layout;
  DropReason bad = DropReason::kNone;
  if (unity) {
    bad = ReadUnityPose(sample.items, sample.item_count, c.read, c.positions);
  } else {
    bad = QuaternionLayout(h, sample.item_count, layout);
    if (bad == DropReason::kNone) bad = ReadQuaternionPose(sample.items, sample.item_count, layout, c.read, c.positions);
  }
  if (bad != DropReason::kNone) return sink.OnDrop(bad);

  Model model = c.model;
  model.layout = layout;
  model.unity = unity;
  const bool judge = !c.unit_judged && !layout.object;
  if (judge) {
    const float spine = unity ? SpineFromRelative(c.positions) : SpineFromGlobal(c.positions);
    model.units_per_meter = spine > kCentimetreSpine ? 100.0 : 1.0;
  }
  if (!Remodel(slot, model, c.tpose, d, sink)) return;
  c.unit_judged = c.unit_judged || judge;
  c.posed = true;
  c.pose_type_ns = d.receive_ns;

  // The sample counter, unwrapped, numbers the frames; it or the time code going back is MVN counting again.
  if (c.counting) {
    const int32_t forward = static_cast<int32_t>(h.sample - c.last_sample);
    if (forward < 0 || h.time_ms < c.last_time_ms) {
      Restart(slot);
    } else {
      c.sequence += static_cast<uint32_t>(forward);
    }
  }
  if (!c.counting) {
    c.counting = true;
    c.sequence = h.sample;
  }
  c.last_sample = h.sample;
  c.last_time_ms = h.time_ms;
  if (c.announced_version != c.version || d.receive_ns - c.announced_ns >= kAnnounceInterval) Announce(slot, d, sink);

  const size_t joints = layout.joints();
  if (unity) {
    std::copy(c.read.begin(), c.read.begin() + static_cast<std::ptrdiff_t>(joints), c.rotations.begin());
  } else {
    LocalRotations(layout, c.read, c.rotations);
  }
  ++c.samples;
  SourcePose pose;
  pose.stream = c.stream;
  pose.session = slot.session;
  pose.sequence = c.sequence;
  pose.capture_time_ns = uint64_t{h.time_ms} * 1'000'000;
  pose.receive_ns = d.receive_ns;
  pose.rotations = std::span<Quat>(c.rotations).first(joints);
  pose.root_position = c.positions[0];
  if (c.time_code && h.time_ms >= c.time_code_clock_ms) {
    constexpr uint64_t kDayMs = 86'400'000;
    pose.timecode = timing::SourceTimecode::Instant((c.time_code_ms + (h.time_ms - c.time_code_clock_ms)) % kDayMs * 1'000'000);
  }
  sink.OnPose(pose, d);
}

}  // namespace animera::xsens
