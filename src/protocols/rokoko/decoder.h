// SPDX-License-Identifier: MIT
//
// Rokoko Studio Live in: the JSON v3 stream (docs/suits.md, "Rokoko Studio Live"). Each datagram is one
// frame of the whole scene, LZ4-framed or plain JSON (payload.h), read by scene_reader.h.
//
// Streams. Every actor is a stream, "rokoko:NAME" after its Studio profile name (actors[].name), so a
// subscriber finds it again across Studio's restarts; one datagram carries poses for all of them. A
// restart is a new session: scene.timestamp going backwards, the actor coming from another address,
// coming back after actor_timeout_ns without a frame, or its dimensions changing its skeleton. Studio
// numbers no frames, so the sequence counts an actor's frames as they come (frames lost on the way
// show as no gap); a timestamp repeated is a duplicate. The capture time is the timestamp. At most
// max_actors actors are followed; one silent for actor_timeout_ns makes room for another.
//
// Skeleton: the built-in rokoko character scaled to the actor's dimensions (actor_skeleton.h),
// announced on an actor's first frame, when it changes or the actor restarts, and once a second after
// (so a server that forgot the stream learns it again). A frame's world rotations become local ones
// (local_rotations.h); joints the frame lacks hold their rest pose. The root translation is the hip's
// position.
//
// Dropped, counted. The meta flags say what an actor must carry: with hasBody the 21 body
// joints, with hasLeftGlove / hasRightGlove that hand's 15 finger joints; an actor missing any, or
// naming a joint twice, is dropped (joints), one with neither body nor gloves gives no pose
// (rokoko_no_body). Faces and props are ignored and counted (rokoko_face, rokoko_prop). A datagram that
// breaks the format (rokoko, rokoko_lz4, rokoko_json, rokoko_version, rokoko_layout) is dropped whole;
// an actor's own faults drop that actor's frame only.
//
// Frame path: Decode allocates nothing once an actor is followed and a frame as long has been read; new
// actors, new skeletons and texts longer than any before (the buffers double, up to 1 MiB) allocate.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "protocols/ingress.h"
#include "protocols/rokoko/actor_skeleton.h"
#include "protocols/rokoko/payload.h"
#include "protocols/rokoko/scene_reader.h"
#include "protocols/source_slots.h"

namespace animera::rokoko {

struct DecoderOptions {
  size_t max_actors = 16;                    // actors followed at once
  uint64_t actor_timeout_ns = 1'000'000'000;  // an actor missing this long comes back as a new run
  uint64_t announce_every_ns = 1'000'000'000;
};

class Decoder final : public IngressDecoder {
 public:
  explicit Decoder(DecoderOptions options = {});
  void Decode(Datagram& datagram, IngressSink& sink) override;
  // One line per actor: its stream, sender, frames and restarts.
  std::string Summary() const override;

 private:
  struct Actor {
    std::string stream;
    net::Endpoint from;
    BodyScale scale;
    Skeleton skeleton;
    uint64_t skeleton_fingerprint = 0;  // 0: no skeleton yet
    bool refused = false;               // `refused_scale` gave no skeleton: not tried again
    BodyScale refused_scale;
    bool announce = true;               // due at the next frame: new, changed or restarted
    uint64_t announced_ns = 0;
    bool running = false;               // a frame of the current session was accepted
    double timestamp = 0;               // of the last frame accepted
    uint64_t sequence = 0;
    uint64_t last_frame_ns = 0;
    uint64_t frames = 0, restarts = 0;
    std::array<Quat, kRokokoJoints> rotations{};  // the last pose sent: the engine reads it until EndBatch
  };
  using Actors = SourceSlots<std::string, Actor>;
  void OnActor(const ActorFrame& a, const SceneFrame& scene, const Datagram& d, IngressSink& sink);
  void Restart(Actors::Slot& slot);
  void Announce(Actors::Slot& slot, const Datagram& d, IngressSink& sink);

  DecoderOptions options_;
  Payload payload_;
  SceneReader reader_;
  Actors actors_;
  std::string key_;                          // the name looked up, in storage kept from call to call
  std::array<Quat, kRokokoJoints> scratch_;  // a pose being made: copied to its actor once it is good
};

}  // namespace animera::rokoko
