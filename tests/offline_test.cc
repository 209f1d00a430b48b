// SPDX-License-Identifier: MIT
//
// The offline front: a whole clip through the rig, written as CSV and as BVH, read back and compared.
#include <cstdio>
#include <sstream>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "io/skeleton_file.h"
#include "io/formats.h"
#include "base/text_reader.h"
#include "rig/retarget_clip.h"
#include "io/csv.h"
#include "oracle.h"
#include "rig/retarget_builder.h"
#include "test_support.h"

namespace animera {
namespace {

struct Clip {
  BvhFile source;
  Skeleton target;
  Retarget rig;
  Motion motion;
};
Clip RetargetOntoHumanIk() {
  Clip c;
  c.source = std::move(LoadBvh(test::Capture("01_01.bvh")).value());
  c.target = std::move(LoadSkeletonFile(test::BuiltinCharacter("humanik.skel")).value().skeleton);
  c.rig = std::move(BuildRetarget(c.source.skeleton, c.target, AutoJointMap(c.source.skeleton, c.target)).value());
  c.motion = RetargetClip(c.rig, c.source.motion);
  return c;
}

TEST(Offline, ClipMatchesTheOracleFrameByFrame) {
  const Clip c = RetargetOntoHumanIk();
  test::OracleRig oracle;
  oracle.source = &c.source.skeleton;
  oracle.target = &c.target;
  oracle.source_of_target = AutoJointMap(c.source.skeleton, c.target).source_of_target;
  for (const Quat& q : c.rig.target_rest_local) oracle.target_rest_local.push_back(ToGlmD(q));
  for (size_t f = 0; f < c.motion.frame_count(); f += 11) {
    const std::vector<glm::dquat> want = test::OracleRetarget(oracle, c.source.motion.Frame(f));
    for (size_t j = 0; j < c.target.size(); ++j) {
      ASSERT_TRUE(test::RotationNear(ToGlmD(c.motion.Frame(f)[j]), want[j], 1e-5)) << "frame " << f << " " << c.target[j].name;
    }
  }
}

TEST(Offline, ReportsProgressToTheEnd) {
  Clip c = RetargetOntoHumanIk();
  size_t calls = 0, last = 0, total = 0;
  RetargetClip(c.rig, c.source.motion, [&](size_t done, size_t of) {
    EXPECT_GT(done, last);
    last = done, total = of, ++calls;
  });
  EXPECT_EQ(last, c.source.motion.frame_count());
  EXPECT_EQ(total, c.source.motion.frame_count());
  EXPECT_GT(calls, 10u);
  EXPECT_LT(calls, 200u);  // a display, not a per-frame callback
}

TEST(Offline, CsvHasOneRowPerJointPerFrameWithLocalTransforms) {
  const Clip c = RetargetOntoHumanIk();
  const std::string csv = FormatRetargetCsv(c.target, c.motion);
  std::istringstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "frame,joint,qx,qy,qz,qw,px,py,pz");
  size_t rows = 0;
  while (std::getline(in, line)) {
    size_t frame = 0;
    char joint[64] = {};
    float v[7];
    ASSERT_EQ(std::sscanf(line.c_str(), "%zu,%63[^,],%f,%f,%f,%f,%f,%f,%f", &frame, joint, &v[0], &v[1], &v[2], &v[3],
                          &v[4], &v[5], &v[6]),
              9)
        << line;
    const size_t j = rows % c.target.size();
    EXPECT_EQ(frame, rows / c.target.size());
    EXPECT_EQ(joint, c.target[j].name);
    const Quat& q = c.motion.Frame(frame)[j];
    EXPECT_NEAR(v[0], q.x, 1e-7f);
    EXPECT_NEAR(v[3], q.w, 1e-7f);
    const Vec3 p = j == c.motion.translated_joint ? c.motion.root_positions[frame] : c.target[j].offset;
    EXPECT_NEAR(v[4], p.x, 1e-4f);
    EXPECT_NEAR(v[5], p.y, 1e-4f);
    EXPECT_NEAR(v[6], p.z, 1e-4f);
    ++rows;
    if (rows > 5000) break;  // enough rows to cover many frames of every joint
  }
  EXPECT_GT(rows, 5000u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), static_cast<long>(1 + c.motion.frame_count() * c.target.size()));
}

TEST(Offline, BvhOutputReadsBackAsTheSameMotion) {
  const Clip c = RetargetOntoHumanIk();
  const std::string path = ::testing::TempDir() + "/animera_offline_test.bvh";
  Result<CharacterFile> target = LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly());
  ASSERT_TRUE(target.ok());
  std::vector<BvhJointChannels> channels = target->channels;
  channels[0].channels.insert(channels[0].channels.begin(), {Channel::kXposition, Channel::kYposition, Channel::kZposition});
  ASSERT_TRUE(SaveBvh(path, c.target, c.motion, &channels).ok());
  Result<BvhFile> back = LoadBvh(path);
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_EQ(back->motion.frame_count(), c.motion.frame_count());
  ASSERT_EQ(back->skeleton.size(), c.target.size());
  // BVH nests joints depth first, so a skeleton listed otherwise comes back in another order: match names.
  std::vector<int> written(c.target.size());
  for (size_t j = 0; j < c.target.size(); ++j) {
    written[j] = back->skeleton.Find(c.target[j].name);
    ASSERT_GE(written[j], 0) << c.target[j].name;
  }
  for (size_t f = 0; f < c.motion.frame_count(); f += 13) {
    for (size_t j = 0; j < c.target.size(); ++j) {
      // BVH has no rest rotations: what it stores per joint is the full local rotation.
      ASSERT_TRUE(test::RotationNear(back->motion.Frame(f)[written[j]], c.motion.Frame(f)[j], 1e-5))
          << "frame " << f << " " << c.target[j].name;
    }
    EXPECT_NEAR(back->motion.root_positions[f].y, c.motion.root_positions[f].y, 1e-3);
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera
