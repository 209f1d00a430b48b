// SPDX-License-Identifier: MIT
//
// The Rokoko Studio decoder's drops (rokoko_harness.h): liblz4's frames of every kind decompress, each kind
// of bad datagram is dropped with its reason, faces and props are ignored and counted, and an actor's own
// fault drops only that actor's frame.
#include <string>
#include <vector>

#include "protocols/rokoko/lz4_frame.h"
#include "protocols/rokoko/payload.h"
#include "rokoko_harness.h"

namespace animera {
namespace {

using namespace rokoko_harness;

TEST(Rokoko, Liblz4FramesOfEveryKindDecompress) {
  EXPECT_EQ(rokoko::XxHash32({}), 0x02CC5D05u);  // the empty input's, from xxHash's own tests
  Studio studio(Plain());
  const std::vector<uint8_t> json = studio.Frame(1, Bent());
  // 300 KiB of text: several 64 KiB blocks, linked or not, each with its checksum or not, and the
  // content's size and checksum (a 32-bit xxHash over the whole text: ours and liblz4's agree).
  const std::string text = Padded(json, 300'000);
  for (const bool largest : {false, true}) {
    for (const int flags : {0, 0x20, 0x10, 0x08, 0x04, 0x3C}) {
      rokoko::Decoder decoder;
      RecordingSink sink;
      Feed(decoder, sink, Lz4(text, largest, flags));
      EXPECT_EQ(sink.total_drops(), 0u) << "flags " << flags << (largest ? " in 4 MiB blocks" : "");
      ASSERT_EQ(sink.poses.size(), 1u);
      for (size_t j = 0; j < kRokokoJoints; ++j) EXPECT_TRUE(test::RotationNear(sink.poses[0].rotations[j], Bent()[j], 1e-6));
    }
  }
}

TEST(Rokoko, EachKindOfBadDatagramIsDroppedWithItsReason) {
  Studio studio(Plain());
  const std::string good = studio.Json(1, Rest());
  const auto drop = [](const std::vector<uint8_t>& bytes, bool truncated = false) {
    rokoko::Decoder decoder;
    RecordingSink sink;
    Feed(decoder, sink, bytes, 1'000'000, 50000, truncated);
    EXPECT_TRUE(sink.poses.empty());
    EXPECT_TRUE(sink.announcements.empty());
    return OnlyDrop(sink);
  };
  const auto text = [&](const std::string& json) { return drop(std::vector<uint8_t>(json.begin(), json.end())); };
  EXPECT_EQ(drop({}), DropReason::kEmpty);
  EXPECT_EQ(drop(std::vector<uint8_t>(good.begin(), good.end()), true), DropReason::kTooLarge);
  EXPECT_EQ(text("hello"), DropReason::kRokokoNotRokoko);
  EXPECT_EQ(text("[1, 2]"), DropReason::kRokokoNotRokoko);
  EXPECT_EQ(drop({'/', 'V', 'M', 'C', 0, 0, 0, 0}), DropReason::kRokokoNotRokoko);
  EXPECT_EQ(drop(Lz4("not json")), DropReason::kRokokoNotRokoko);
  // LZ4: cut short, with bytes after its end, or decompressing past the bound.
  const std::vector<uint8_t> frame = Lz4(good);
  EXPECT_EQ(drop(std::vector<uint8_t>(frame.begin(), frame.end() - 5)), DropReason::kRokokoLz4);
  std::vector<uint8_t> longer = frame;
  longer.push_back('x');
  EXPECT_EQ(drop(longer), DropReason::kRokokoLz4);
  EXPECT_EQ(drop(Lz4("{" + std::string(rokoko::kMaxText, ' ') + "}")), DropReason::kRokokoLz4);
  std::vector<uint8_t> corrupt = frame;
  corrupt[6] ^= 0xFF;  // the frame descriptor's checksum no longer matches
  EXPECT_EQ(drop(corrupt), DropReason::kRokokoLz4);
  corrupt = frame;
  corrupt[4] |= 0x01;  // a dictionary we do not have
  EXPECT_EQ(drop(corrupt), DropReason::kRokokoLz4);
  corrupt = frame;
  corrupt[frame.size() / 2] ^= 0x55;  // a block's bytes
  EXPECT_EQ(drop(corrupt), DropReason::kRokokoLz4);
  for (const bool block : {true, false}) {
    std::vector<uint8_t> checked = Lz4(good, false, block ? 0x10 : 0x04);
    checked[checked.size() - (block ? 9 : 1)] ^= 0x01;  // the block's checksum, or the content's
    EXPECT_EQ(drop(checked), DropReason::kRokokoLz4) << (block ? "block" : "content");
  }
  // JSON that does not parse.
  EXPECT_EQ(text(good.substr(0, good.size() / 2)), DropReason::kRokokoJson);
  EXPECT_EQ(text(good + " {}"), DropReason::kRokokoJson);
  EXPECT_EQ(text(Replace(good, "\"fps\":60", "\"fps\":6x0")), DropReason::kRokokoJson);
  EXPECT_EQ(text(Replace(good, "\"timestamp\":", "\"timestamp\":1e400,\"t\":")), DropReason::kRokokoJson);
  // Versions other than 3, and Studio 1's v2.5, which says 3 and carries trackers.
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":2")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":4")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":\"3\"")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"versions\":3")), DropReason::kRokokoVersion);
  EXPECT_EQ(text(Replace(good, "\"version\":3", "\"version\":3,\"trackers\":[]")), DropReason::kRokokoVersion);
  EXPECT_EQ(drop(Lz4(R"({"version":2,"timestamp":0,"props":[],"trackers":[],"faces":[],"actors":[]})")), DropReason::kRokokoVersion);
  // Fields missing or of the wrong type.
  EXPECT_EQ(text(Replace(good, "\"scene\"", "\"stage\"")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"fps\":60", "\"fps\":\"60\"")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"timestamp\":", "\"time\":")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"name\":\"Performer\"", "\"name\":7")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"name\":\"Performer\",", "")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"meta\"", "\"metadata\"")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"hasBody\":true", "\"hasBody\":1")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"actors\":[", "\"actors\":[7,")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, "\"props\":[]", "\"props\":{}")), DropReason::kRokokoLayout);
  const std::string hip = "\"hip\":{\"position\":{\"x\":0,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}";
  ASSERT_NE(good.find(hip), std::string::npos);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"position\":{\"x\":0,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0}}")),
            DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}")), DropReason::kRokokoLayout);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":[0,0,0,1]")), DropReason::kRokokoLayout);
  // An actor's own faults: not finite for a float, not a unit rotation, joints missing or repeated.
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"position\":{\"x\":0,\"y\":1e39,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}")),
            DropReason::kNonFinite);
  EXPECT_EQ(text(Replace(good, hip, "\"hip\":{\"position\":{\"x\":0,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":2}}")),
            DropReason::kNotNormalized);
  EXPECT_EQ(text(Replace(good, hip + ",", "")), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Replace(good, hip, hip + "," + hip)), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(HandBuilt("Nobody", 1, {}, R"("hasBody":false,"hasGloves":false,"hasFace":false)")), DropReason::kRokokoNoBody);
  EXPECT_EQ(text(HandBuilt("Gloved", 1, {}, R"("hasBody":true,"hasGloves":true,"hasLeftGlove":true)")), DropReason::kJointCountMismatch);
  EXPECT_EQ(text(Replace(good, "\"hipHeight\":", "\"hipHeight\":1e12,\"x\":")), DropReason::kBadSkeleton);
  EXPECT_EQ(text(Replace(good, "\"name\":\"Performer\"", "\"name\":\"" + std::string(300, 'P') + "\"")), DropReason::kStreamName);
}

TEST(Rokoko, FacesAndPropsAreIgnoredAndCountedAndTheBodyIsUsed) {
  emulators::RokokoScene scene = Plain();
  scene.face = true;
  scene.props = 2;
  Studio studio(scene);
  rokoko::Decoder decoder;
  RecordingSink sink;
  const std::string json = studio.Json(0, Rest());
  EXPECT_NE(json.find("\"jawOpen\":0"), std::string::npos);
  Feed(decoder, sink, json);
  EXPECT_EQ(sink.dropped(DropReason::kRokokoFace), 1u);
  EXPECT_EQ(sink.dropped(DropReason::kRokokoProp), 2u);
  EXPECT_EQ(sink.total_drops(), 3u);
  EXPECT_EQ(sink.poses.size(), 1u);
  // A scene with neither actors nor props gives nothing.
  RecordingSink empty;
  Feed(decoder, empty, std::string(R"({"version":3,"fps":60,"scene":{"timestamp":5,"actors":[],"props":[]}})"));
  EXPECT_EQ(empty.total_drops(), 0u);
  EXPECT_TRUE(empty.poses.empty());
  EXPECT_TRUE(empty.announcements.empty());
}

TEST(Rokoko, AnActorsOwnFaultDropsOnlyThatActorsFrame) {
  emulators::RokokoScene both = Plain();
  both.more_actors = {"Second"};
  Studio studio(both, "First");
  const std::string second_hip = "\"hip\":{\"position\":{\"x\":1,\"y\":0.95,\"z\":0},\"rotation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}},";
  rokoko::Decoder decoder;
  RecordingSink sink;
  Feed(decoder, sink, Replace(studio.Json(0, Rest()), second_hip, ""));
  EXPECT_EQ(OnlyDrop(sink), DropReason::kJointCountMismatch);
  ASSERT_EQ(sink.poses.size(), 1u);
  EXPECT_EQ(sink.poses[0].stream, "rokoko:First");
}

}  // namespace
}  // namespace animera
