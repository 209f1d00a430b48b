// SPDX-License-Identifier: MIT
//
// The BVH reader's bad input (bvh_harness.h): each break of a small valid file is an error naming the file
// and the line, extreme but finite values are read, and every truncation, random bytes and random token
// edits either parse or fail so.
#include <random>
#include <string>

#include "bvh_harness.h"

namespace animera {
namespace {

using namespace bvh_harness;

// --- Bad input -------------------------------------------------------------------------------------

TEST(Bvh, SmallFileIsValid) {
  Result<BvhFile> file = ParseBvh(kSmall, "small.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->motion.frame_count(), 2u);
  EXPECT_TRUE(file->warnings.empty());
}

TEST(Bvh, RejectsEmptyFile) {
  EXPECT_TRUE(Mentions(ErrorOf("", "empty.bvh"), "empty.bvh:1:"));
  EXPECT_TRUE(Mentions(ErrorOf("\n \r\n\t\n", "blank.bvh"), "blank.bvh:3:"));
}

TEST(Bvh, RejectsOtherFormats) {
  const std::string message = ErrorOf("animera-skeleton 1\njoint Hips - offset 0 0 0\n", "rig.skel");
  EXPECT_TRUE(Mentions(message, "rig.skel:1:"));
  EXPECT_TRUE(Mentions(message, "HIERARCHY"));
}

TEST(Bvh, RejectsTruncatedHierarchy) {
  const std::string message = ErrorOf(kSmall.substr(0, kSmall.find("    End Site")), "cut.bvh");
  EXPECT_TRUE(Mentions(message, "cut.bvh:9:"));
  EXPECT_TRUE(Mentions(message, "'Spine'"));
}

TEST(Bvh, RejectsMissingBrace) {
  const std::string message = ErrorOf(Replace(kSmall, "  {\n    OFFSET 0 10 0", "    OFFSET 0 10 0"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:7:"));
  EXPECT_TRUE(Mentions(message, "'Spine'"));
}

TEST(Bvh, RejectsTruncatedFrameLine) {
  const std::string text = kSmall.substr(0, kSmall.find("31 41 51 61"));
  const std::string message = ErrorOf(text, "cut.bvh");
  EXPECT_TRUE(Mentions(message, "cut.bvh:20: frame 1 has 5 values, expected 9"));
}

TEST(Bvh, RejectsLongFrameLine) {
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "40 50 60\n", "40 50 60 70\n")), "bad.bvh:19: frame 0 has 10 values, expected 9"));
}

TEST(Bvh, RejectsFewerFramesThanHeader) {
  const std::string message = ErrorOf(Replace(kSmall, "Frames: 2", "Frames: 3"), "short.bvh");
  EXPECT_TRUE(Mentions(message, "short.bvh:20:"));
  EXPECT_TRUE(Mentions(message, "after 2 frame lines"));
  EXPECT_TRUE(Mentions(message, "says 3"));
}

TEST(Bvh, HugeFrameCountDoesNotAllocateForIt) {
  const std::string message = ErrorOf(Replace(kSmall, "Frames: 2", "Frames: 4000000000000000000"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:20:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frames: 2", "Frames: 99999999999999999999")), "bad.bvh:17:"));
}

TEST(Bvh, ReadsFrameHeaderHoweverSpaced) {
  std::string text = Replace(kSmall, "Frames: 2", "Frames:2");
  text = Replace(text, "Frame Time: 0.5", "Frame\tTime :  .5");
  Result<BvhFile> file = ParseBvh(text, "spaced.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->motion.frame_count(), 2u);
  EXPECT_DOUBLE_EQ(file->motion.frame_time, 0.5);
}

TEST(Bvh, RejectsBadFrameHeader) {
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frames: 2\n", "")), "bad.bvh:17:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frames: 2", "Frames: -2")), "bad.bvh:17:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frames: 2", "Frames: 2.5")), "bad.bvh:17:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frames: 2", "Frames:")), "bad.bvh:17:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frames: 2", "Frames: 1 0")), "bad.bvh:17:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frame Time: 0.5", "Frame Time: 0.5 0.5")), "bad.bvh:18:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frame Time: 0.5", "Frame Time: 0")), "bad.bvh:18:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frame Time: 0.5", "Frame Time: -1")), "bad.bvh:18:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frame Time: 0.5", "Frame Time: nan")), "bad.bvh:18:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "Frame Time: 0.5\n", "")), "bad.bvh:18:"));
  EXPECT_TRUE(Mentions(ErrorOf(kSmall.substr(0, kSmall.find("Frames"))), "bad.bvh:16:"));
  EXPECT_TRUE(Mentions(ErrorOf(kSmall.substr(0, kSmall.find("Frame Time"))), "bad.bvh:17:"));
}

TEST(Bvh, RejectsChannelCountMismatch) {
  const std::string message =
      ErrorOf(Replace(kSmall, "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 4 Xrotation Yrotation Zrotation"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:9:"));
  EXPECT_TRUE(Mentions(message, "'Spine'"));
  EXPECT_TRUE(Mentions(message, "4"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "CHANNELS 3 Zrotation", "CHANNELS 7 Zrotation")), "bad.bvh:9:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "CHANNELS 3 Zrotation", "CHANNELS -1 Zrotation")), "bad.bvh:9:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS")), "bad.bvh:9:"));
}

TEST(Bvh, RejectsUnknownOrRepeatedChannel) {
  std::string message = ErrorOf(Replace(kSmall, "Xrotation Yrotation\n    End", "Xrot Yrotation\n    End"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:9:"));
  EXPECT_TRUE(Mentions(message, "'Spine'"));
  EXPECT_TRUE(Mentions(message, "'Xrot'"));
  message = ErrorOf(Replace(kSmall, "Xrotation Yrotation\n    End", "Xrotation Zrotation\n    End"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:9:"));
  EXPECT_TRUE(Mentions(message, "'Zrotation'"));
}

TEST(Bvh, RejectsNonNumericValue) {
  const std::string message = ErrorOf(Replace(kSmall, "4 5 6 11 21 31 41", "4 5 6 11 21 31 4l"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:20:"));
  EXPECT_TRUE(Mentions(message, "'4l'"));
  EXPECT_TRUE(Mentions(message, "'Spine' Zrotation"));
}

TEST(Bvh, RejectsNanAndInfinity) {
  // 1e39 is a finite double but not a finite float, which positions are kept as.
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "infinity", "1e999", "1e39", "0x1p3", "+-4", "--4", "4,5"}) {
    const std::string message = ErrorOf(Replace(kSmall, "4 5 6", std::string("4 ") + bad + " 6"));
    EXPECT_TRUE(Mentions(message, "bad.bvh:20:")) << bad;
    EXPECT_TRUE(Mentions(message, "'Hips' Yposition")) << bad;
  }
  std::string message = ErrorOf(Replace(kSmall, "OFFSET 0 10 0", "OFFSET 0 nan 0"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:8:"));
  EXPECT_TRUE(Mentions(message, "'Spine'"));
  // Beyond float range for an offset.
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "OFFSET 0 10 0", "OFFSET 0 1e39 0")), "bad.bvh:8:"));
}

TEST(Bvh, AcceptsExtremeButFiniteValues) {
  std::string text = Replace(kSmall, "OFFSET 0 10 0", "OFFSET 1e-50 1e6 -0");
  text = Replace(text, "4 5 6 11 21 31", "4 5 6 1e300 -1e-320 31");
  Result<BvhFile> file = ParseBvh(text, "extreme.bvh");
  ASSERT_TRUE(file.ok()) << file.message();
  EXPECT_EQ(file->skeleton[1].offset.x, 0.0f);
  EXPECT_EQ(file->skeleton[1].offset.y, 1e6f);
  EXPECT_TRUE(IsFinite(file->motion.Frame(1)[0]));
  EXPECT_NEAR(Norm(file->motion.Frame(1)[0]), 1.0f, 1e-5f);
}

// Past kMaxCoordinate nothing is a body, and lengths times scales would run out of float.
TEST(Bvh, RejectsAnOffsetPastAMillionUnits) {
  const std::string message = ErrorOf(Replace(kSmall, "OFFSET 0 10 0", "OFFSET 0 3e38 0"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:8:")) << message;
  EXPECT_TRUE(Mentions(message, "'Spine'")) << message;
  EXPECT_TRUE(Mentions(message, "3e38")) << message;
}

TEST(Bvh, RejectsSecondRoot) {
  const std::string text = Replace(kSmall, "MOTION\n", "ROOT Prop\n{\n  OFFSET 0 0 0\n  CHANNELS 0\n}\nMOTION\n");
  const std::string message = ErrorOf(text, "two.bvh");
  EXPECT_TRUE(Mentions(message, "two.bvh:16:"));
  EXPECT_TRUE(Mentions(message, "ROOT"));
  EXPECT_TRUE(Mentions(message, "'Hips'"));
  // Inside the first root too.
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "  JOINT Spine", "  ROOT Spine")), "bad.bvh:6:"));
}

TEST(Bvh, RejectsTwoEndSites) {
  const std::string text = Replace(kSmall, "    }\n  }\n", "    }\n    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n");
  const std::string message = ErrorOf(text);
  EXPECT_TRUE(Mentions(message, "bad.bvh:14:"));
  EXPECT_TRUE(Mentions(message, "'Spine'"));
  EXPECT_TRUE(Mentions(message, "line 10"));
}

TEST(Bvh, RejectsDuplicateJointName) {
  const std::string message = ErrorOf(Replace(kSmall, "JOINT Spine", "JOINT Hips"));
  EXPECT_TRUE(Mentions(message, "bad.bvh:6:"));
  EXPECT_TRUE(Mentions(message, "'Hips'"));
}

TEST(Bvh, RejectsMalformedHierarchyLines) {
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "OFFSET 0 10 0", "OFFSET 0 10")), "bad.bvh:8:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "    OFFSET 0 10 0\n", "")), "bad.bvh:13:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "    OFFSET 0 10 0\n", "    OFFSET 0 10 0\n    OFFSET 0 1 0\n")),
                       "bad.bvh:9:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "      OFFSET 0 5 0\n", "      OFFSET 0 5 0\n      CHANNELS 0\n")),
                       "bad.bvh:13:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "  JOINT Spine", "  JOINT")), "bad.bvh:6:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "  JOINT Spine", "  BONE Spine")), "bad.bvh:6:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "}\nMOTION", "}\n}\nMOTION")), "bad.bvh:16:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "  }\n}\nMOTION", "  }\nMOTION")), "bad.bvh:15:"));
  EXPECT_TRUE(Mentions(ErrorOf(Replace(kSmall, "HIERARCHY\nROOT", "HIERARCHY\nJOINT")), "bad.bvh:2:"));
}

// Every prefix of a valid file either parses or fails with a message naming the file and a line.
TEST(Bvh, SurvivesEveryTruncation) {
  for (size_t length = 0; length < kSmall.size(); ++length) {
    Result<BvhFile> file = ParseBvh(kSmall.substr(0, length), "cut.bvh");
    if (!file.ok()) {
      EXPECT_EQ(file.message().rfind("cut.bvh:", 0), 0u) << length << ": " << file.message();
    }
  }
}

TEST(Bvh, RejectsRandomBytes) {
  std::mt19937 random(1234);
  for (int trial = 0; trial < 500; ++trial) {
    std::string bytes(random() % 600, '\0');
    for (char& c : bytes) c = static_cast<char>(random() & 0xff);
    if (trial % 2 == 1) bytes = "HIERARCHY\nROOT a\n{\n" + bytes;
    Result<BvhFile> file = ParseBvh(bytes, "noise.bvh");
    ASSERT_FALSE(file.ok()) << trial;
    EXPECT_EQ(file.message().rfind("noise.bvh:", 0), 0u) << file.message();
  }
}

// Random edits of a valid file, token by token: nothing crashes and every error names the file.
TEST(Bvh, SurvivesRandomTokenEdits) {
  const std::vector<std::string> words = {"{", "}", "ROOT", "JOINT", "End", "Site", "OFFSET", "CHANNELS", "MOTION",
                                          "Frames:", "Frame", "Time:", "6", "0", "-1", "1e40", "nan", "Xrotation",
                                          "Yposition", "\n", "\r\n", "\t", "3", "x"};
  std::mt19937 random(99);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string text = kSmall;
    for (int edit = 0; edit < 3; ++edit) {
      const size_t at = random() % text.size();
      const size_t erase = random() % 6;
      text.replace(at, std::min(erase, text.size() - at), words[random() % words.size()]);
    }
    Result<BvhFile> file = ParseBvh(text, "edited.bvh");
    if (!file.ok()) {
      EXPECT_EQ(file.message().rfind("edited.bvh:", 0), 0u) << file.message();
    } else {
      EXPECT_EQ(file->motion.rotations.size(), file->motion.frame_count() * file->skeleton.size());
    }
  }
}

}  // namespace
}  // namespace animera
