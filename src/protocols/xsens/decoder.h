// SPDX-License-Identifier: MIT
//
// Xsens MVN in: MVN Animate's or Analyze's network streamer (docs/suits.md, "Xsens MVN"). Big-endian
// datagrams with a 24-byte header (protocols/xsens/wire.h). The wire facts are Xsens' "MVN real-time
// network streaming Protocol Specification" (MV0305P rev. N), and for what it leaves open (the
// character id's offset, objects as one-segment characters, finger names, props before fingers)
// Xsens' ROS 2 driver (xsens/xsens_mvn_ros2, src/pkgs/xsens_mvn_ros2_stream).
//
// Streams. MVN streams every character of its scene to one port, each datagram tagged with the
// character's id; objects it tracks (props as characters of their own) are characters too. Each
// character of each sender host is one stream: "xsens:NAME" once its meta data datagram has named it,
// "xsens:ID" before (":ID" added while another character of the host has the name). Parsing one
// character's datagrams never touches another's state. At most max_characters are followed; one
// silent for character_timeout_ns makes room.
//
// Sessions. A new source port, a sample counter or time code that goes backwards (not a wrap of the
// counter), a new name, and a skeleton that changes after it was announced (a new T-pose, another
// segment count or pose type) each begin a new session. The sample counter, unwrapped, is the
// sequence; the time code (milliseconds since MVN's recording clock started) the capture time.
//
// Timecode. A pose carries, as its source's timecode (an instant since midnight), the last Time Code
// datagram's HH:MM:SS.mmm plus the recording clock's milliseconds between that datagram's header and
// the pose's: the time code of its own sample when MVN sends one per sample. None before the first
// time code datagram, or once the recording clock went back past it (a new recording).
//
// Poses. Quaternion poses (type 02; global rotations, each joint's local rotation is its parent's
// inverse times its own) or Unity poses (type 05; local rotations, Unity's axes), whichever the
// character streams: the other type is dropped while the first keeps coming, and taken (a new
// skeleton) once the first has been silent for a second. A sample split over several datagrams is
// put back together (protocols/xsens/sample.h). The Pelvis' position is the root's translation.
//
// Skeleton (protocols/xsens/model.h): the built-in character's T-pose until the character's own T-pose
// (type 13) arrives. The unit is metres, or centimetres (the `unit` option, or by default judged from
// the first T-pose or, before one, the first pose: a spine longer than 5 units is in centimetres).
// Announced with each meta data and T-pose datagram, before a pose when it changed, and before a pose
// at least once a second (so a stream the engine forgot while its performer was away comes back).
//
// Frame path: Decode reads in place and allocates nothing once a character's skeleton is built.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "protocols/ingress.h"
#include "protocols/source_slots.h"
#include "protocols/xsens/character_info.h"
#include "protocols/xsens/model.h"
#include "protocols/xsens/sample.h"

namespace animera::xsens {

inline constexpr uint64_t kAnnounceInterval = 1'000'000'000;  // ns
inline constexpr uint64_t kPoseTypeTimeout = 1'000'000'000;   // ns

struct DecoderOptions {
  std::optional<uint8_t> character;                   // follow only this character id
  std::optional<double> units_per_meter;              // 1 or 100; unset: judged per character
  size_t max_characters = 16;                         // characters (of every sender host) followed at once
  uint64_t character_timeout_ns = 10'000'000'000ull;  // a character silent this long makes room
};

class Decoder final : public IngressDecoder {
 public:
  explicit Decoder(DecoderOptions options = {});
  void Decode(Datagram& datagram, IngressSink& sink) override;
  // One line per character: its id and host, stream, samples, segments, unit, pose type, last time code.
  std::string Summary() const override;

 private:
  struct Key {
    net::Endpoint host;
    uint8_t id = 0;
    friend bool operator==(const Key&, const Key&) = default;
  };
  struct Character {
    std::string stream;
    std::string name;  // from the meta data; empty: none yet
    uint16_t port = 0;
    Model model;
    bool posed = false;        // a pose has set the model's layout and pose type
    bool unit_judged = false;  // the unit was judged (from a T-pose, a pose or the option)
    TPose tpose;
    Skeleton skeleton;
    uint64_t version = 0;            // +1 per new skeleton
    uint64_t announced_version = 0;  // the version last announced; 0: none yet
    uint64_t announced_ns = 0;
    uint64_t pose_type_ns = 0;  // when a pose of the model's type last came
    SampleAssembler assembler;
    std::vector<Quat> read, rotations;  // the sample being read; the pose last sent
    std::vector<Vec3> positions;
    bool counting = false;  // a sample has been taken in this session
    uint32_t last_sample = 0, last_time_ms = 0;
    uint64_t sequence = 0;
    uint64_t samples = 0;
    std::optional<std::array<char, 12>> time_code;
    // The last time code datagram: its HH:MM:SS.mmm in ms, and its header's time (MVN's recording
    // clock, ms), so a pose's time code is that plus the recording clock's time since.
    uint64_t time_code_ms = 0;
    uint32_t time_code_clock_ms = 0;
  };
  using Characters = SourceSlots<Key, Character>;

  Characters::Slot* CharacterFor(const Header& h, const Datagram& d, IngressSink& sink);
  void OnMeta(Characters::Slot& slot, const Header& h, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink);
  void OnTPose(Characters::Slot& slot, const Header& h, std::span<const uint8_t> payload, const Datagram& d, IngressSink& sink);
  void OnPosePart(Characters::Slot& slot, const Header& h, std::span<const uint8_t> payload, Datagram& d, IngressSink& sink);
  void OnSample(Characters::Slot& slot, const SampleAssembler::Step& sample, Datagram& d, IngressSink& sink);
  // Makes `model` and `tpose` the character's, with a new skeleton when they make another; false
  // (kBadSkeleton counted) when they make none.
  bool Remodel(Characters::Slot& slot, const Model& model, const TPose& tpose, const Datagram& d, IngressSink& sink);
  void Announce(Characters::Slot& slot, const Datagram& d, IngressSink& sink);
  void Restart(Characters::Slot& slot);
  std::string StreamName(const Key& key, const std::string& name) const;

  DecoderOptions options_;
  Characters characters_;
};

}  // namespace animera::xsens
