// SPDX-License-Identifier: MIT
#include "protocols/mocopi/decoder.h"

#include <cmath>
#include <cstring>

#include "rig/mocopi_skeleton.h"

namespace animera::mocopi {
namespace {

// One TLV field: its four-letter name and its value.
struct Field {
  std::string_view name;
  std::span<const uint8_t> value;
};

// Reads the fields of a container one by one, stopping at the first that runs past its end.
class Fields {
 public:
  explicit Fields(std::span<const uint8_t> bytes) : bytes_(bytes) {}
  // False at the end, or (truncated() then true) at a field that does not fit.
  bool Next(Field& f) {
    if (at_ == bytes_.size()) return false;
    if (bytes_.size() - at_ < 8) return truncated_ = true, false;
    uint32_t length = 0;
    std::memcpy(&length, bytes_.data() + at_, 4);  // little-endian, as the build requires
    if (length > bytes_.size() - at_ - 8) return truncated_ = true, false;
    f.name = std::string_view(reinterpret_cast<const char*>(bytes_.data() + at_ + 4), 4);
    f.value = bytes_.subspan(at_ + 8, length);
    at_ += 8 + length;
    return true;
  }
  bool truncated() const { return truncated_; }

 private:
  std::span<const uint8_t> bytes_;
  size_t at_ = 0;
  bool truncated_ = false;
};

template <typename T>
bool Read(std::span<const uint8_t> value, T& out) {
  if (value.size() != sizeof(T)) return false;
  std::memcpy(&out, value.data(), sizeof(T));
  return true;
}

// A bone's `tran`: rotation x, y, z, w, then translation x, y, z.
bool ReadTransform(std::span<const uint8_t> value, Quat& q, Vec3& p) {
  float v[7];
  if (value.size() != sizeof v) return false;
  std::memcpy(v, value.data(), sizeof v);
  q = Quat{v[0], v[1], v[2], v[3]};
  p = Vec3(v[4], v[5], v[6]);
  return true;
}

constexpr uint16_t kNoParentId = 0xFFFF;

uint64_t Fingerprint(std::span<const uint8_t> bytes) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h == 0 ? 1 : h;
}

std::string HostText(const net::Endpoint& e) {
  std::string text = e.WithPort(0).ToString();
  return text.substr(0, text.rfind(':'));
}

// The bone's name: Sony's for the 27 ids of its table, "bone_N" beyond.
std::string BoneName(uint16_t id) {
  return id < kMocopiBones ? MocopiSkeleton()[id].name : "bone_" + std::to_string(id);
}

}  // namespace

Decoder::Decoder(DecoderOptions options) : options_(std::move(options)), senders_(options_.max_senders, options_.sender_timeout_ns) {}

std::string Decoder::Summary() const {
  std::string out;
  for (const auto& s : senders_.slots()) {
    out += "mocopi sender " + HostText(s->key) + ": stream " + s->state.stream + ", " + std::to_string(s->state.frames) +
           " frames, " + std::to_string(s->state.skeleton.size()) + " bones\n";
  }
  return out;
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  if (d.bytes.empty()) return sink.OnDrop(DropReason::kEmpty);
  // head { ftyp, vrsn }, sndf { ipad, rcvp }, then skdf or fram.
  Fields top(d.bytes);
  Field f;
  std::span<const uint8_t> skdf, fram;
  bool head = false;
  while (top.Next(f)) {
    if (f.name == "head") {
      Fields h(f.value);
      Field g;
      bool typed = false;
      uint8_t version = 0;
      bool versioned = false;
      while (h.Next(g)) {
        if (g.name == "ftyp") typed = std::string_view(reinterpret_cast<const char*>(g.value.data()), g.value.size()) == "sony motion format";
        if (g.name == "vrsn") versioned = Read(g.value, version);
      }
      if (h.truncated()) return sink.OnDrop(DropReason::kMocopiTruncated);
      if (!typed) return sink.OnDrop(DropReason::kMocopiNotMocopi);
      if (!versioned || version != 1) return sink.OnDrop(DropReason::kMocopiVersion);
      head = true;
    } else if (!head) {
      return sink.OnDrop(DropReason::kMocopiNotMocopi);  // the head comes first
    } else if (f.name == "skdf") {
      skdf = f.value;
    } else if (f.name == "fram") {
      fram = f.value;
    }
  }
  if (top.truncated()) {
    // Cut short after a head's name is a mocopi packet cut short; anything else is not one.
    const bool named = d.bytes.size() >= 8 && std::memcmp(d.bytes.data() + 4, "head", 4) == 0;
    return sink.OnDrop(head || named ? DropReason::kMocopiTruncated : DropReason::kMocopiNotMocopi);
  }
  if (!head) return sink.OnDrop(DropReason::kMocopiNotMocopi);
  if (skdf.empty() == fram.empty()) return sink.OnDrop(DropReason::kMocopiBones);  // neither (or both)

  bool made = false;
  Senders::Slot* slot = senders_.FindOrMake(d.from.WithPort(0), d.receive_ns, made);
  if (slot == nullptr) return sink.OnDrop(DropReason::kSourceSenders);
  Sender& s = slot->state;
  if (made) {
    s.stream = options_.stream.empty() ? "mocopi:" + HostText(d.from) : options_.stream;
    s.port = d.from.port();
  } else if (d.from.port() != s.port) {
    // The app started again: a new socket.
    s.port = d.from.port();
    slot->session = NewSession();
    s.last_frame = 0;
  }
  if (!skdf.empty()) return OnDefinition(*slot, skdf, d, sink);
  OnFrame(*slot, fram, d, sink);
}

void Decoder::OnDefinition(Senders::Slot& slot, std::span<const uint8_t> skdf, const Datagram& d, IngressSink& sink) {
  Sender& s = slot.state;
  const uint64_t fingerprint = Fingerprint(skdf);
  if (fingerprint != s.definition) {
    // Read aside and taken only when it validates, so a bad definition leaves the last one in place.
    Fields outer(skdf);
    Field bons;
    if (!outer.Next(bons) || bons.name != "bons") return sink.OnDrop(outer.truncated() ? DropReason::kMocopiTruncated : DropReason::kMocopiBones);
    struct Bone {
      uint16_t id = 0, parent = kNoParentId;
      Quat rest = kIdentityQuat;
      Vec3 offset{0.0f};
    };
    std::vector<Bone> bones;
    Fields list(bons.value);
    Field bndt;
    while (list.Next(bndt)) {
      if (bndt.name != "bndt") continue;
      Bone b;
      bool id = false, parent = false, tran = false;
      Fields fields(bndt.value);
      Field g;
      while (fields.Next(g)) {
        if (g.name == "bnid") id = Read(g.value, b.id);
        if (g.name == "pbid") parent = Read(g.value, b.parent);
        if (g.name == "tran") tran = ReadTransform(g.value, b.rest, b.offset);
      }
      if (fields.truncated()) return sink.OnDrop(DropReason::kMocopiTruncated);
      if (!id || !parent || !tran) return sink.OnDrop(DropReason::kMocopiBones);
      bones.push_back(b);
    }
    if (list.truncated()) return sink.OnDrop(DropReason::kMocopiTruncated);
    // Bone ids are 0..n-1, each once, every parent before its child: the joint order is the id order.
    if (bones.empty() || bones.size() > kMaxJoints) return sink.OnDrop(DropReason::kMocopiBones);
    std::vector<const Bone*> by_id(bones.size(), nullptr);
    for (const Bone& b : bones) {
      if (b.id >= bones.size() || by_id[b.id] != nullptr) return sink.OnDrop(DropReason::kMocopiBones);
      by_id[b.id] = &b;
    }
    SkeletonBuilder builder("mocopi");
    builder.SetAxes(kMocopiAxes);
    for (size_t id = 0; id < by_id.size(); ++id) {
      const Bone& b = *by_id[id];
      const bool root = b.parent == kNoParentId;
      if (root != (id == 0) || (!root && b.parent >= id)) return sink.OnDrop(DropReason::kBadSkeleton);
      for (float v : {b.rest.x, b.rest.y, b.rest.z, b.rest.w, b.offset.x, b.offset.y, b.offset.z}) {
        if (!std::isfinite(v)) return sink.OnDrop(DropReason::kNonFinite);
      }
      if (std::abs(Norm(b.rest) - 1.0f) > kNormTolerance) return sink.OnDrop(DropReason::kNotNormalized);
      // The app writes identity as w = -1; the same rotation, kept with w >= 0 so equal skeletons compare equal.
      const Quat rest = FromGlm(glm::normalize(ToGlm(b.rest.w < 0 ? Quat{-b.rest.x, -b.rest.y, -b.rest.z, -b.rest.w} : b.rest)));
      builder.Add(BoneName(b.id), root ? "" : BoneName(b.parent), b.offset, rest);
    }
    Result<Skeleton> skeleton = builder.Build("mocopi sender " + d.from.ToString());
    if (!skeleton) return sink.OnDrop(DropReason::kBadSkeleton);
    const bool changed = s.definition != 0;
    s.skeleton = std::move(*skeleton);
    s.rotations.assign(s.skeleton.size(), kIdentityQuat);
    s.seen.assign(s.skeleton.size(), 0);
    s.definition = fingerprint;
    if (changed) {
      slot.session = NewSession();  // another skeleton: the frames that follow are a new run
      s.last_frame = 0;
    }
  }
  const SkeletonAnnouncement a{
      s.stream, slot.session, s.definition ^ slot.session,
      [](const void* context, const std::string&) -> Result<Skeleton> { return *static_cast<const Skeleton*>(context); },
      &s.skeleton};
  sink.OnSkeleton(a, d);
}

void Decoder::OnFrame(Senders::Slot& slot, std::span<const uint8_t> fram, Datagram& d, IngressSink& sink) {
  Sender& s = slot.state;
  if (s.definition == 0) return sink.OnDrop(DropReason::kUnknownStream);
  uint32_t number = 0;
  double unix_time = 0;
  bool numbered = false;
  std::span<const uint8_t> btrs;
  Fields fields(fram);
  Field f;
  while (fields.Next(f)) {
    if (f.name == "fnum") numbered = Read(f.value, number);
    if (f.name == "uttm") Read(f.value, unix_time);
    if (f.name == "btrs") btrs = f.value;
  }
  if (fields.truncated()) return sink.OnDrop(DropReason::kMocopiTruncated);
  if (!numbered) return sink.OnDrop(DropReason::kMocopiBones);
  std::fill(s.seen.begin(), s.seen.end(), 0);
  Vec3 root(0.0f);
  size_t count = 0;
  Fields list(btrs);
  Field btdt;
  while (list.Next(btdt)) {
    if (btdt.name != "btdt") continue;
    uint16_t id = 0;
    Quat q = kIdentityQuat;
    Vec3 p(0.0f);
    bool has_id = false, has_tran = false;
    Fields bone(btdt.value);
    Field g;
    while (bone.Next(g)) {
      if (g.name == "bnid") has_id = Read(g.value, id);
      if (g.name == "tran") has_tran = ReadTransform(g.value, q, p);
    }
    if (bone.truncated()) return sink.OnDrop(DropReason::kMocopiTruncated);
    if (!has_id || !has_tran || id >= s.rotations.size() || s.seen[id]) return sink.OnDrop(DropReason::kMocopiBones);
    s.seen[id] = 1;
    s.rotations[id] = q;
    if (id == 0) root = p;
    ++count;
  }
  if (list.truncated()) return sink.OnDrop(DropReason::kMocopiTruncated);
  if (count != s.rotations.size()) return sink.OnDrop(DropReason::kJointCountMismatch);
  if (!std::isfinite(root.x) || !std::isfinite(root.y) || !std::isfinite(root.z)) return sink.OnDrop(DropReason::kNonFinite);
  // A frame number that goes backwards is the app counting again: a new run.
  if (number < s.last_frame) slot.session = NewSession();
  s.last_frame = number;
  ++s.frames;
  SourcePose pose;
  pose.stream = s.stream;
  pose.session = slot.session;
  pose.sequence = number;
  // The app's Unix time, when it is one (1970 to 2200): anything else is no capture time, not a frame to drop.
  pose.capture_time_ns = unix_time > 0 && unix_time < 7.3e9 ? static_cast<uint64_t>(unix_time * 1e9) : 0;
  pose.receive_ns = d.receive_ns;
  pose.rotations = s.rotations;
  pose.root_position = root;
  sink.OnPose(pose, d);
}

}  // namespace animera::mocopi
