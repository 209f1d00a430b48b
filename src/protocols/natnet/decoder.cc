// SPDX-License-Identifier: MIT
#include "protocols/natnet/decoder.h"

#include <cmath>
#include <cstdio>

#include "protocols/natnet/frame.h"

namespace animera::natnet {
namespace {

std::string HostText(const net::Endpoint& e) {
  const std::string text = e.WithPort(0).ToString();
  return text.substr(0, text.rfind(':'));
}

std::string VersionText(Version v) { return std::to_string(v.major) + "." + std::to_string(v.minor); }

// An actor's session: its Motive's, mixed with its definition, so a changed definition is a new run
// of that stream alone and a restart of Motive one of every stream.
uint64_t SessionOf(uint64_t server_session, uint64_t fingerprint) {
  uint64_t z = server_session ^ (fingerprint * 0x9E3779B97F4A7C15ull);  // splitmix64's finaliser
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return z == 0 ? 1 : z;
}

const char* CoordinatesText(Coordinates c) {
  return c == Coordinates::kLocal ? "local" : c == Coordinates::kGlobal ? "global" : "undecided";
}

Actor* Find(std::vector<std::unique_ptr<Actor>>& actors, ActorDescription::Kind kind, int32_t id) {
  for (auto& a : actors) {
    if (a->kind() == kind && a->id() == id) return a.get();
  }
  return nullptr;
}

}  // namespace

Result<DecoderOptions> ParseDecoderOptions(std::span<const std::pair<std::string, std::string>> settings) {
  DecoderOptions options;
  for (const auto& [key, value] : settings) {
    if (key == "server") {
      Result<net::Endpoint> server = net::Endpoint::Parse(value, kCommandPort);
      if (!server) return MakeError("server: " + server.message());
      options.server = *server;
    } else if (key == "version") {
      const std::optional<Version> v = ParseVersion(value);
      if (!v || !Decodable(*v)) return MakeError("version: '" + value + "' is not a NatNet version we decode (2.0 to 4.x, as M.m)");
      options.version = *v;
    } else if (key == "coordinates") {
      if (value == "local") {
        options.coordinates = Coordinates::kLocal;
      } else if (value == "global") {
        options.coordinates = Coordinates::kGlobal;
      } else if (value == "auto") {
        options.coordinates = Coordinates::kAuto;
      } else {
        return MakeError("coordinates: '" + value + "' is none of local, global, auto");
      }
    } else {
      return MakeError("unknown setting '" + key + "' (server, version, coordinates)");
    }
  }
  return options;
}

Decoder::Decoder(DecoderOptions options)
    : options_(std::move(options)),
      conversation_(options_.server, options_.timing),
      servers_(options_.max_servers, options_.server_timeout_ns) {}

Version Decoder::VersionOf(const Server& s) const {
  if (s.info) return s.info->natnet;
  return options_.version.value_or(kDefaultVersion);
}

size_t Decoder::Outgoing(uint64_t now_ns, std::span<OutgoingDatagram> out) { return conversation_.Due(now_ns, out); }

std::string Decoder::Summary() const {
  std::string out;
  if (const std::optional<net::Endpoint>& server = conversation_.server()) {
    out += "natnet client of " + server->ToString() + ": " + std::to_string(conversation_.sent()) + " requests sent\n";
  }
  for (const auto& slot : servers_.slots()) {
    const Server& s = slot->state;
    out += "natnet server " + HostText(slot->key) + ": ";
    if (s.info) {
      const uint8_t* v = s.info->app_version;
      out += std::string(s.info->app_name()) + " " + std::to_string(v[0]) + "." + std::to_string(v[1]) + "." + std::to_string(v[2]) + "." +
             std::to_string(v[3]) + ", " + (s.info->multicast ? "multicast" : "unicast") + ", ";
    }
    out += "NatNet " + VersionText(VersionOf(s)) + ", " + std::to_string(s.frames) + " frames\n";
    for (const auto& a : s.actors) {
      const bool skeleton = a->kind() == ActorDescription::Kind::kSkeleton;
      out += "natnet " + std::string(skeleton ? "skeleton " : "rigid body ") + std::to_string(a->id()) + ": stream " + a->stream() + ", " +
             std::to_string(a->skeleton().size()) + (skeleton ? " bones, " : " joint, ") + std::to_string(a->frames) + " frames, " +
             CoordinatesText(a->coordinates()) + " coordinates\n";
    }
  }
  return out;
}

void Decoder::Decode(Datagram& d, IngressSink& sink) {
  if (d.truncated) return sink.OnDrop(DropReason::kTooLarge);
  if (d.bytes.empty()) return sink.OnDrop(DropReason::kEmpty);
  if (d.bytes.size() < kHeaderSize) return sink.OnDrop(DropReason::kNatNetNotNatNet);
  Reader header(d.bytes);
  const auto id = static_cast<MessageId>(header.Get<uint16_t>());
  const uint16_t size = header.Get<uint16_t>();
  switch (id) {
    case MessageId::kServerInfo:
    case MessageId::kModelDef:
    case MessageId::kFrameOfData:
      break;
    case MessageId::kConnect:
    case MessageId::kRequest:
    case MessageId::kResponse:
    case MessageId::kRequestModelDef:
    case MessageId::kRequestFrameOfData:
    case MessageId::kMessageString:
    case MessageId::kDisconnect:
    case MessageId::kKeepAlive:
    case MessageId::kUnrecognizedRequest:
      return sink.OnDrop(DropReason::kNatNetIgnored);
    default:
      return sink.OnDrop(DropReason::kNatNetNotNatNet);
  }
  if (size > d.bytes.size() - kHeaderSize) return sink.OnDrop(DropReason::kNatNetTruncated);
  if (size < d.bytes.size() - kHeaderSize) return sink.OnDrop(DropReason::kNatNetLayout);  // bytes after the message
  const std::span<const uint8_t> payload = std::span<const uint8_t>(d.bytes).subspan(kHeaderSize);

  // A host is followed from the first message it sends that is used: one dropped leaves the decoder as it was.
  Servers::Slot* slot = servers_.Find(d.from.WithPort(0), d.receive_ns);
  if (conversation_.FromServer(d.from)) conversation_.OnHeard(d.receive_ns);
  if (id == MessageId::kServerInfo) return OnServerInfo(slot, payload, d, sink);
  if (id == MessageId::kModelDef) return OnDefinitions(slot, payload, d, sink);
  OnFrame(slot, payload, d, sink);
}

Decoder::Servers::Slot* Decoder::Follow(Servers::Slot* slot, const Datagram& d, IngressSink& sink) {
  if (slot != nullptr) return slot;
  bool made = false;
  slot = servers_.FindOrMake(d.from.WithPort(0), d.receive_ns, made);
  if (slot == nullptr) sink.OnDrop(DropReason::kSourceSenders);
  return slot;
}

void Decoder::OnServerInfo(Servers::Slot* slot, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink) {
  ServerInfo info;
  if (!ParseServerInfo(payload, info)) return sink.OnDrop(DropReason::kNatNetLayout);
  if (!Decodable(info.natnet)) return sink.OnDrop(DropReason::kNatNetVersion);
  if ((slot = Follow(slot, d, sink)) == nullptr) return;
  if (conversation_.FromServer(d.from)) conversation_.OnServerInfo(d.receive_ns, info.multicast);
  Server& s = slot->state;
  if (s.info && *s.info != info) {
    // Another Motive run, or another version: the frames that follow are a new run, and definitions
    // are read again with the version it states.
    slot->session = NewSession();
    s.numbered = false;
    s.definitions = 0;
  }
  s.info = info;
}

void Decoder::OnDefinitions(Servers::Slot* slot, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink) {
  const uint64_t fingerprint = Fingerprint(payload);
  if (slot == nullptr || fingerprint != slot->state.definitions) {
    // Read aside and taken only when something of it can be used: a bad message leaves the last
    // definitions in place.
    const Version version = slot != nullptr ? VersionOf(slot->state) : options_.version.value_or(kDefaultVersion);
    if (const DropReason r = ParseModelDefinitions(payload, Layout(version), read_); r != DropReason::kNone) {
      return sink.OnDrop(r);
    }
    std::vector<std::unique_ptr<Actor>>* old_actors = slot != nullptr ? &slot->state.actors : nullptr;
    std::vector<std::unique_ptr<Actor>> next;
    bool dropped = false;
    const auto drop = [&](DropReason r) {
      sink.OnDrop(r);
      dropped = true;
    };
    for (const ActorDescription& description : read_.actors) {
      if (next.size() == options_.max_actors) {
        drop(DropReason::kSourceSenders);
        continue;
      }
      const bool skeleton = description.kind == ActorDescription::Kind::kSkeleton;
      const std::string stream =
          "natnet:" + (description.name.empty() ? (skeleton ? "skeleton_" : "rigid_body_") + std::to_string(description.id) : description.name);
      bool taken = false;
      for (const auto& a : next) taken |= a->stream() == stream || (a->kind() == description.kind && a->id() == description.id);
      if (taken) {
        drop(DropReason::kBadSkeleton);  // two actors of one name or id
        continue;
      }
      // An actor described as before keeps its state (the coordinates it was decided to use).
      Actor* old = old_actors != nullptr ? Find(*old_actors, description.kind, description.id) : nullptr;
      if (old != nullptr && old->fingerprint() == description.fingerprint && old->stream() == stream) {
        for (auto& a : *old_actors) {
          if (a.get() == old) next.push_back(std::move(a));
        }
        continue;
      }
      auto actor = std::make_unique<Actor>();
      if (const DropReason r = actor->Build(description, stream); r != DropReason::kNone) {
        drop(r);
        continue;
      }
      next.push_back(std::move(actor));
    }
    if (next.empty() && dropped) return;  // nothing of it usable: each actor's drop is counted
    if ((slot = Follow(slot, d, sink)) == nullptr) return;
    slot->state.actors = std::move(next);
    slot->state.definitions = fingerprint;
  }
  if (conversation_.FromServer(d.from)) conversation_.OnDefinitions(d.receive_ns);
  // Definitions of no skeleton or rigid body are used too: Motive has none now.
  for (const auto& a : slot->state.actors) {
    const uint64_t session = SessionOf(slot->session, a->fingerprint());
    const SkeletonAnnouncement announcement{
        a->stream(), session, a->fingerprint() ^ session,
        [](const void* context, const std::string&) -> Result<Skeleton> { return *static_cast<const Skeleton*>(context); },
        &a->skeleton()};
    sink.OnSkeleton(announcement, d);
  }
}

void Decoder::OnFrame(Servers::Slot* slot, std::span<const uint8_t> payload, Datagram& d, IngressSink& sink) {
  const Layout layout(slot != nullptr ? VersionOf(slot->state) : options_.version.value_or(kDefaultVersion));
  FrameView frame;
  if (const DropReason r = ParseFrame(payload, layout, frame); r != DropReason::kNone) return sink.OnDrop(r);
  if ((frame.params & kFrameModelsChanged) != 0 && conversation_.FromServer(d.from)) conversation_.OnModelsChanged();
  if (frame.rigid_bodies == 0 && frame.skeletons == 0) return sink.OnDrop(DropReason::kNatNetIgnored);  // markers only
  if (slot == nullptr) return sink.OnDrop(DropReason::kUnknownStream);  // a host that described nothing
  Server& s = slot->state;
  // The frame counts once it gives a pose. A frame number that goes backwards is Motive counting again
  // (a restart, a take played from its start): a new session.
  const uint32_t number = static_cast<uint32_t>(frame.number);
  bool counted = false;
  const auto emit = [&](Actor& actor, Vec3 root) {
    if (!counted) {
      counted = true;
      if (s.numbered && number < s.last_frame) slot->session = NewSession();
      s.numbered = true;
      s.last_frame = number;
      ++s.frames;
    }
    Emit(*slot, actor, frame, root, d, sink);
  };

  Reader bodies(frame.rigid_body_bytes);
  for (uint32_t i = 0; i < frame.rigid_bodies; ++i) {
    const BodyRecord b = ReadBody(bodies, layout);
    Actor* actor = Find(s.actors, ActorDescription::Kind::kRigidBody, b.id);
    if (actor == nullptr) {
      sink.OnDrop(DropReason::kUnknownStream);
      continue;
    }
    Vec3 root(0.0f);
    if (const DropReason r = actor->Pose(b, root); r != DropReason::kNone) {
      sink.OnDrop(r);
      continue;
    }
    emit(*actor, root);
  }
  Reader skeletons(frame.skeleton_bytes);
  for (uint32_t i = 0; i < frame.skeletons; ++i) {
    const int32_t id = skeletons.I32();
    const uint32_t bones = static_cast<uint32_t>(skeletons.I32());  // checked by ParseFrame
    Actor* actor = Find(s.actors, ActorDescription::Kind::kSkeleton, id);
    if (actor == nullptr) {
      for (uint32_t b = 0; b < bones; ++b) ReadBody(skeletons, layout);
      sink.OnDrop(DropReason::kUnknownStream);
      continue;
    }
    Vec3 root(0.0f);
    if (const DropReason r = actor->Pose(skeletons, bones, layout, options_.coordinates, root); r != DropReason::kNone) {
      sink.OnDrop(r);
      continue;
    }
    emit(*actor, root);
  }
}

void Decoder::Emit(Servers::Slot& slot, Actor& actor, const FrameView& frame, Vec3 root, Datagram& d, IngressSink& sink) {
  SourcePose pose;
  pose.stream = actor.stream();
  pose.session = SessionOf(slot.session, actor.fingerprint());
  pose.sequence = static_cast<uint32_t>(frame.number);
  const double timestamp = frame.timestamp;
  pose.capture_time_ns = std::isfinite(timestamp) && timestamp > 0 && timestamp < 1e9 ? static_cast<uint64_t>(timestamp * 1e9) : 0;
  pose.timecode = SmpteTimecode(frame.timecode);
  pose.receive_ns = d.receive_ns;
  pose.rotations = actor.rotations();
  pose.root_position = root;
  sink.OnPose(pose, d);
}

}  // namespace animera::natnet
