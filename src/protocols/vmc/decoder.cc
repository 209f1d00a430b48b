// SPDX-License-Identifier: MIT
#include "protocols/vmc/decoder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "protocols/source_slots.h"
#include "protocols/vmc/humanoid.h"

namespace animera::vmc {
namespace {

DropReason OscDrop(osc::ReadResult r) {
  switch (r) {
    case osc::ReadResult::kOk: return DropReason::kNone;
    case osc::ReadResult::kEmpty: return DropReason::kEmpty;
    case osc::ReadResult::kNotOsc: return DropReason::kOscNotOsc;
    case osc::ReadResult::kTruncated: return DropReason::kOscTruncated;
    case osc::ReadResult::kBadPadding: return DropReason::kOscPadding;
    case osc::ReadResult::kBadTypeTags: return DropReason::kOscTypeTags;
    case osc::ReadResult::kBadElementSize: return DropReason::kOscElementSize;
    case osc::ReadResult::kTrailingBytes: return DropReason::kOscTrailing;
    case osc::ReadResult::kTooDeep: return DropReason::kOscTooDeep;
    case osc::ReadResult::kTooManyMessages: return DropReason::kOscTooMany;
    case osc::ReadResult::kCount: break;
  }
  return DropReason::kOscNotOsc;
}

// Reads `count` floats; false when an argument is missing or of another type.
bool ReadFloats(osc::Arguments& a, float* out, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    if (!a.NextFloat(out[i])) return false;
  }
  return true;
}

}  // namespace

struct Decoder::Sender {
  struct Bone {
    bool seen = false;
    Vec3 position{0.0f};
    Quat rotation = kIdentityQuat;
    uint64_t frame = 0;  // the frame it was last updated in
  };
  net::Endpoint address;
  std::string stream;
  uint64_t session = 0;
  uint64_t sequence = 0;
  uint64_t last_seen_ns = 0;
  uint64_t last_frame_ns = 0;  // when it last completed a frame; 0: never
  float time = 0.0f;
  bool applies = false;      // has sent /VMC/Ext/Blend/Apply
  bool apply_seen = false;   // in the frame being assembled
  std::vector<Bone> bones;  // humanoid bones (Humanoid() order), or the configured skeleton's joints
  Vec3 root_position{0.0f};
  Quat root_rotation = kIdentityQuat;
  uint64_t frame = 1;        // the frame being assembled
  size_t updated = 0;        // distinct bones updated in it
  size_t previous_updated = 0;
  // Just after a frame completed at the end of a datagram, bones it lacked are late ones of it (a
  // sender whose Apply comes before its last bones), until a bone it had arrives (the next frame).
  bool late = false;
  // The announced skeleton and the pose in its joint order.
  bool announced = false;
  uint64_t version = 0;
  Skeleton skeleton;
  std::vector<int> joint_of_bone;  // -1: not in the skeleton
  std::vector<int> bone_of_joint;
  std::vector<Quat> rotations;
};

Decoder::Decoder(DecoderOptions options) : options_(std::move(options)) {
  if (options_.skeleton) {
    const Skeleton& s = *options_.skeleton;
    for (size_t j = 0; j < s.size(); ++j) skeleton_joints_.emplace(s[j].name, static_cast<int>(j));
  }
}

Decoder::~Decoder() = default;

std::vector<Decoder::SenderInfo> Decoder::Senders() const {
  std::vector<SenderInfo> out;
  for (const auto& s : senders_) out.push_back({s->stream, s->address, s->sequence, s->time, s->applies});
  return out;
}

std::string Decoder::Summary() const {
  std::string out;
  for (const SenderInfo& s : Senders()) {
    char line[64];
    std::snprintf(line, sizeof line, ", last /VMC/Ext/T %.3f s", static_cast<double>(s.time));
    out += "vmc sender " + s.address.ToString() + ": stream " + s.stream + ", " + std::to_string(s.frames) + " frames" + line +
           (s.applies ? "" : ", never sent Apply") + "\n";
  }
  return out;
}

Decoder::Sender* Decoder::SenderFor(const Datagram& d, IngressSink& sink) {
  for (auto& s : senders_) {
    if (s->address == d.from) return s.get();
  }
  // A new sender (allocation is fine: it happens once per performer). Senders streaming frames come
  // before the rest: a newcomer takes the place of the longest-silent sender that is silent past the
  // timeout or has completed no frame for kStreamingNs, and never of one streaming. One host holds at most
  // max_senders_per_host slots (when it holds that many, a newcomer of its own may take only one of
  // them), so a flood of ports from one machine leaves the other slots to other machines.
  size_t of_host = 0;
  for (const auto& s : senders_) of_host += s->address.SameHost(d.from) ? 1 : 0;
  const bool host_full = of_host >= options_.max_senders_per_host;
  std::unique_ptr<Sender>* slot = nullptr;
  if (senders_.size() < options_.max_senders && !host_full) {
    slot = &senders_.emplace_back();
  } else {
    for (auto& s : senders_) {
      const bool silent = d.receive_ns - s->last_seen_ns > options_.sender_timeout_ns;
      const bool streaming = s->last_frame_ns != 0 && d.receive_ns - s->last_frame_ns <= kStreamingNs;
      if ((silent || !streaming) && (!host_full || s->address.SameHost(d.from)) &&
          (slot == nullptr || s->last_seen_ns < (*slot)->last_seen_ns)) {
        slot = &s;
      }
    }
    if (slot == nullptr) {
      sink.OnDrop(DropReason::kVmcSenders);
      return nullptr;
    }
  }
  auto s = std::make_unique<Sender>();
  s->address = d.from;
  s->stream = options_.stream.empty() ? "vmc:" + d.from.ToString() : options_.stream;
  s->session = NewSession();
  s->bones.resize(options_.skeleton ? options_.skeleton->size() : Humanoid().size());
  if (options_.skeleton) {
    // The configured skeleton's bones start at its rest pose.
    for (size_t j = 0; j < s->bones.size(); ++j) s->bones[j].rotation = (*options_.skeleton)[j].rest_rotation;
  }
  *slot = std::move(s);
  return slot->get();
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  sink_ = &sink;
  datagram_ = &d;
  // Read validates the whole datagram before delivering any message, so the sender is looked up (and a
  // new one made) only for valid OSC.
  const osc::ReadStatus status = osc::Read(d.bytes, static_cast<osc::Visitor&>(*this));
  if (!status.ok()) sink.OnDrop(OscDrop(status.result));
  // A frame ends with a datagram, never inside one: messages after its last bone (Root/Pos, status)
  // belong to it. It is complete once it has Apply (from a sender that sends it) and as many bones as
  // the frame before; the first frame has nothing to count against, so Apply alone completes it.
  if (current_ != nullptr) {
    Sender& s = *current_;
    const bool counted = s.previous_updated == 0 ? s.apply_seen : s.updated >= s.previous_updated;
    if (s.updated > 0 && counted && (s.apply_seen || !s.applies)) {
      Complete(s);
      s.late = true;
    }
  }
  current_ = nullptr;
  refused_ = false;
  sink_ = nullptr;
  datagram_ = nullptr;
}

void Decoder::OnMessage(const osc::Message& m, osc::Arguments a) {
  if (current_ == nullptr && !refused_) {
    current_ = SenderFor(*datagram_, *sink_);
    refused_ = current_ == nullptr;
    if (current_ != nullptr) current_->last_seen_ns = datagram_->receive_ns;
  }
  if (current_ == nullptr) return;
  Sender& s = *current_;
  const std::string_view address = m.address;
  if (address == "/VMC/Ext/Bone/Pos" || address == "/VMC/Ext/Root/Pos") {
    std::string_view name;
    float v[7];
    if (!a.NextString(name) || !ReadFloats(a, v, 7)) return sink_->OnDrop(DropReason::kVmcArguments);
    const bool root = address == "/VMC/Ext/Root/Pos";
    // VMC 2.1 appends six floats to Root/Pos (mixed-reality scale and offset), which are not used here.
    if (a.remaining() > (root ? 6u : 0u)) sink_->OnDrop(DropReason::kVmcExtraArguments);
    for (float f : v) {
      if (!std::isfinite(f)) return sink_->OnDrop(DropReason::kNonFinite);
    }
    const Quat q{v[3], v[4], v[5], v[6]};
    // A bone keeps its value until the next one, so a rotation that is not one must not get in.
    if (std::abs(Norm(q) - 1.0f) > kNormTolerance) return sink_->OnDrop(DropReason::kNotNormalized);
    if (root) {
      s.root_position = Vec3(v[0], v[1], v[2]);
      s.root_rotation = q;
      return;
    }
    return OnBone(name, v);
  }
  if (address == "/VMC/Ext/Blend/Apply") {
    s.applies = s.apply_seen = true;
    return;
  }
  if (address == "/VMC/Ext/T") {
    float t = 0;
    if (!a.NextFloat(t)) return sink_->OnDrop(DropReason::kVmcArguments);
    if (a.remaining() > 0) sink_->OnDrop(DropReason::kVmcExtraArguments);
    s.time = t;
    return;
  }
  // The rest of the protocol (blend shape values, status, trackers, camera, settings, pass-through) is
  // not needed to retarget a body.
  if (address.starts_with("/VMC/Ext/") || address.starts_with("/VMC/Thru/")) return;
  sink_->OnDrop(DropReason::kVmcAddress);
}

void Decoder::OnBone(std::string_view name, const float v[7]) {
  Sender& s = *current_;
  int bone = -1;
  if (options_.skeleton) {
    const auto it = skeleton_joints_.find(name);
    bone = it == skeleton_joints_.end() ? -1 : it->second;
  } else {
    bone = HumanoidBone(name);
  }
  if (bone < 0) return sink_->OnDrop(DropReason::kVmcBone);
  Sender::Bone& b = s.bones[static_cast<size_t>(bone)];
  if (s.late && b.frame + 1 != s.frame) {
    // Lacking from the frame that just went out: a late bone of it. It counts towards that frame's size,
    // so the next frame waits for it; its value is the next frame's until that one sends its own.
    b.frame = s.frame - 1;
    ++s.previous_updated;
  } else {
    s.late = false;
    if (b.frame == s.frame) Complete(s, true);  // the bone again: the next frame has begun
    ++s.updated;
    b.frame = s.frame;
  }
  b.seen = true;
  b.position = Vec3(v[0], v[1], v[2]);
  b.rotation = Quat{v[3], v[4], v[5], v[6]};
}

void Decoder::Announce(Sender& s) {
  // Built aside and taken only when it validates, so a failure leaves the last skeleton in place.
  std::vector<int> joint_of_bone(s.bones.size(), -1), bone_of_joint;
  Skeleton skeleton;
  if (options_.skeleton) {
    skeleton = *options_.skeleton;
    for (size_t j = 0; j < s.bones.size(); ++j) joint_of_bone[j] = static_cast<int>(j), bone_of_joint.push_back(static_cast<int>(j));
  } else {
    // The bones sent, in the humanoid's order (parents first), each under its nearest sent ancestor;
    // the Hips, the humanoid's root, must be among them.
    const Skeleton& h = Humanoid();
    if (!s.bones[0].seen) return;
    std::vector<Joint> joints;
    std::vector<Vec3> world(h.size(), Vec3(0.0f));  // rest positions relative to the Hips
    float lowest = 0.0f;
    for (size_t b = 0; b < h.size(); ++b) {
      if (!s.bones[b].seen) continue;
      int parent = h[b].parent;
      while (parent != kNoParent && !s.bones[static_cast<size_t>(parent)].seen) parent = h[static_cast<size_t>(parent)].parent;
      Joint& joint = joints.emplace_back();
      joint.name = h[b].name;
      if (b != 0) {
        joint.parent = joint_of_bone[static_cast<size_t>(parent)];
        joint.offset = s.bones[b].position;
        world[b] = world[static_cast<size_t>(parent)] + joint.offset;
      }
      lowest = std::min(lowest, world[b].y);
      joint_of_bone[b] = static_cast<int>(bone_of_joint.size());
      bone_of_joint.push_back(static_cast<int>(b));
    }
    // The Hips' position is root motion, so its rest height comes from the legs: the lowest bone on y = 0.
    joints[0].offset = Vec3(0.0f, -lowest, 0.0f);
    SkeletonBuilder builder("VMC humanoid");
    builder.SetAxes(kUnityAxes);
    for (Joint& j : joints) builder.Add(std::move(j));
    Result<Skeleton> done = builder.Build("VMC sender " + s.address.ToString());
    if (!done) return;
    skeleton = std::move(*done);
  }
  s.skeleton = std::move(skeleton);
  s.joint_of_bone = std::move(joint_of_bone);
  s.bone_of_joint = std::move(bone_of_joint);
  s.rotations.assign(s.skeleton.size(), kIdentityQuat);
  s.announced = true;
  ++s.version;
  const SkeletonAnnouncement a{
      s.stream, s.session, s.session ^ (s.version * 0x9E3779B97F4A7C15ull),
      [](const void* context, const std::string&) -> Result<Skeleton> { return static_cast<const Sender*>(context)->skeleton; }, &s};
  sink_->OnSkeleton(a, *datagram_);
}

void Decoder::Complete(Sender& s, bool late) {
  if (s.updated == 0) return;  // nothing new since the last frame
  // A bone the skeleton lacks, or one that moved, needs a new skeleton first.
  bool changed = !s.announced;
  if (!options_.skeleton && s.announced) {
    for (size_t b = 0; b < s.bones.size() && !changed; ++b) {
      if (!s.bones[b].seen) continue;
      const int j = s.joint_of_bone[b];
      if (j < 0) changed = true;
      else if (j > 0 && glm::length(s.bones[b].position - s.skeleton[static_cast<size_t>(j)].offset) > kOffsetTolerance) changed = true;
    }
  }
  if (changed) Announce(s);
  if (!s.announced) {
    sink_->OnDrop(DropReason::kBadSkeleton);  // no Hips yet: nothing to hang the skeleton from
  } else {
    const AxisChange change = AxisChange::Between(kUnityAxes, s.skeleton.axes());
    for (size_t j = 0; j < s.rotations.size(); ++j) {
      s.rotations[j] = change.Rotation(s.bones[static_cast<size_t>(s.bone_of_joint[j])].rotation);
    }
    // The avatar root carries the Hips (joint 0).
    const Sender::Bone& hips = s.bones[static_cast<size_t>(s.bone_of_joint[0])];
    s.rotations[0] = change.Rotation(s.root_rotation * hips.rotation);
    SourcePose pose;
    pose.stream = s.stream;
    pose.session = s.session;
    pose.sequence = ++s.sequence;
    pose.capture_time_ns = datagram_->receive_ns;
    pose.receive_ns = datagram_->receive_ns;
    pose.rotations = s.rotations;
    pose.root_position = change.Position(s.root_position + Rotate(s.root_rotation, hips.position));
    pose.late = late;
    sink_->OnPose(pose, *datagram_);
  }
  s.previous_updated = s.updated;
  s.updated = 0;
  s.apply_seen = false;
  s.last_frame_ns = datagram_->receive_ns;
  ++s.frame;
}

}  // namespace animera::vmc
