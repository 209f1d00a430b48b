// SPDX-License-Identifier: MIT
#include "protocols/axis/decoder.h"

#include <algorithm>
#include <cstring>

#include "base/text_reader.h"
#include "protocols/axis/binary_frame.h"
#include "protocols/axis/text_frame.h"
#include "rig/axis_skeleton.h"

namespace animera::axis {
namespace {

// Equal skeletons give equal values, so announcements of one skeleton compare equal across sessions.
uint64_t Fingerprint(const Skeleton& s) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a over names, parents, offsets and end sites
  const auto mix = [&h](const void* p, size_t n) {
    for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<const uint8_t*>(p)[i]) * 1099511628211ull;
  };
  for (const Joint& j : s.joints()) {
    mix(j.name.data(), j.name.size());
    mix(&j.parent, sizeof j.parent);
    mix(&j.offset, sizeof j.offset);
    const Vec3 end = j.end_site.value_or(Vec3(0.0f));
    mix(&end, sizeof end);
  }
  return h == 0 ? 1 : h;
}

std::string HostText(const net::Endpoint& e) {
  std::string text = e.WithPort(0).ToString();
  return text.substr(0, text.rfind(':'));
}

bool Printable(std::string_view name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) { return c >= 0x20 && c < 0x7F; });
}

// Frame numbers are u32: one more than half the range behind the last is taken as having wrapped.
constexpr uint32_t kHalfRange = 0x80000000u;

}  // namespace

Status CheckSkeleton(const Skeleton& skeleton, const std::string& file) {
  const Skeleton& axis = AxisSkeleton();
  if (skeleton.size() != axis.size()) {
    return MakeError(file + ": " + std::to_string(skeleton.size()) + " joints; Axis Neuron broadcasts " +
                     std::to_string(axis.size()) + " bones, in the order of its BVH export");
  }
  if (skeleton.axes() != axis.axes()) {
    return MakeError(file + ": axes " + ToString(skeleton.axes()) + "; Axis Neuron's are BVH's (" + ToString(axis.axes()) + ")");
  }
  for (size_t j = 0; j < axis.size(); ++j) {
    if (skeleton[j].rest_rotation != kIdentityQuat) {
      return MakeError(file + ": joint " + Quoted(skeleton[j].name) + " has a rest rotation; in Axis Neuron's BVH all zero is the rest pose");
    }
    const int parent = skeleton[j].parent;
    if (skeleton[j].name != axis[j].name || parent != axis[j].parent) {
      return MakeError(file + ": joint " + std::to_string(j) + " is " + Quoted(skeleton[j].name) + " under " +
                       (parent < 0 ? std::string("nothing") : Quoted(skeleton[static_cast<size_t>(parent)].name)) +
                       "; Axis Neuron's bone " + std::to_string(j) + " is " + Quoted(axis[j].name) + " under " +
                       (axis[j].parent < 0 ? std::string("nothing") : Quoted(axis[static_cast<size_t>(axis[j].parent)].name)));
    }
  }
  return Ok{};
}

Decoder::Decoder(DecoderOptions options)
    : options_(std::move(options)),
      skeleton_(options_.skeleton ? options_.skeleton.get() : &AxisSkeleton()),
      fingerprint_(Fingerprint(*skeleton_)),
      senders_(options_.max_senders, options_.sender_timeout_ns),
      avatars_(options_.max_avatars, options_.sender_timeout_ns),
      scratch_(skeleton_->size(), kIdentityQuat) {}

std::string Decoder::Summary() const {
  std::string out;
  for (const auto& slot : avatars_.slots()) {
    const Avatar& a = slot->state;
    out += "axis avatar " + std::to_string(slot->key.index) + " from " + HostText(slot->key.host) + ": stream " + a.stream +
           ", " + std::to_string(a.frames) + " frames, " + std::string(FormName(a.form)) +
           (a.layout.displacement ? ", with displacement" : ", without displacement") +
           (a.layout.reference ? ", with the reference bone\n" : "\n");
  }
  return out;
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  if (d.bytes.empty()) return sink.OnDrop(DropReason::kEmpty);
  bool made = false;
  Senders::Slot* sender = senders_.FindOrMake(d.from, d.receive_ns, made);
  if (sender == nullptr) return sink.OnDrop(DropReason::kSourceSenders);
  datagram_ = &d;
  sink_ = &sink;
  sender->state.assembler.Add(d.bytes, *this);
  datagram_ = nullptr;
  sink_ = nullptr;
}

void Decoder::OnDrop(DropReason reason) { sink_->OnDrop(reason); }

void Decoder::OnBinaryFrame(std::span<const uint8_t> bytes) {
  Frame frame;
  if (const DropReason r = ReadBinaryFrame(bytes, skeleton_->size(), values_, frame); r != DropReason::kNone) return OnDrop(r);
  OnFrame(frame);
}

void Decoder::OnTextFrame(std::string_view text) {
  Frame frame;
  if (const DropReason r = ReadTextFrame(text, skeleton_->size(), values_, frame); r != DropReason::kNone) return OnDrop(r);
  OnFrame(frame);
}

void Decoder::OnFrame(const Frame& frame) {
  const Datagram& d = *datagram_;
  // Read aside first, so a frame that is dropped takes no avatar's room and leaves its last pose alone.
  Vec3 root(0.0f);
  if (const DropReason r = ReadPose(frame.values, frame.layout, options_.rotation, scratch_, root); r != DropReason::kNone) {
    return OnDrop(r);
  }
  AvatarKey key{d.from.WithPort(0), frame.avatar_index, static_cast<uint8_t>(frame.name.size()), {}};
  std::memcpy(key.name.data(), frame.name.data(), frame.name.size());
  bool made = false;
  Avatars::Slot* slot = avatars_.FindOrMake(key, d.receive_ns, made);
  if (slot == nullptr) return OnDrop(DropReason::kSourceSenders);
  Avatar& a = slot->state;
  if (made) {
    a.stream = "axis:" + (Printable(frame.name) ? std::string(frame.name) : std::to_string(frame.avatar_index));
    a.rotations.resize(scratch_.size());
  }
  std::copy(scratch_.begin(), scratch_.end(), a.rotations.begin());

  // A new run of Axis Neuron's, or the same one going on.
  bool restart = made;
  if (!made) {
    const bool backwards = frame.numbered && frame.frame_index < a.last_index && a.last_index - frame.frame_index < kHalfRange;
    const bool silent = !frame.numbered && d.receive_ns - a.last_frame_ns > options_.restart_silence_ns;
    restart = d.from.port() != a.port || frame.form != a.form || backwards || silent;
  }
  if (restart) {
    if (!made) slot->session = NewSession();
    a.epoch = 0;
    a.sequence = 0;
  } else if (frame.numbered && frame.frame_index < a.last_index) {
    ++a.epoch;  // wrapped around
  }
  a.port = d.from.port();
  a.form = frame.form;
  a.layout = frame.layout;
  a.last_index = frame.frame_index;
  a.last_frame_ns = d.receive_ns;
  a.sequence = frame.numbered ? (a.epoch << 32 | frame.frame_index) : a.sequence + 1;
  ++a.frames;
  if (a.announced_session != slot->session || d.receive_ns >= a.next_announce_ns) Announce(*slot);

  SourcePose pose;
  pose.stream = a.stream;
  pose.session = slot->session;
  pose.sequence = a.sequence;
  pose.receive_ns = d.receive_ns;
  pose.rotations = a.rotations;
  pose.root_position = root;
  sink_->OnPose(pose, d);
}

void Decoder::Announce(Avatars::Slot& slot) {
  Avatar& a = slot.state;
  a.announced_session = slot.session;
  a.next_announce_ns = datagram_->receive_ns + options_.announce_interval_ns;
  const SkeletonAnnouncement announcement{
      a.stream, slot.session, fingerprint_ ^ slot.session,
      [](const void* context, const std::string&) -> Result<Skeleton> { return *static_cast<const Skeleton*>(context); },
      skeleton_};
  sink_->OnSkeleton(announcement, *datagram_);
}

}  // namespace animera::axis
