// SPDX-License-Identifier: MIT
//
// The registry of character file formats (io/formats.h): content before extension, the built-in
// characters by name, clips only when asked for, errors that name the file.
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "base/text_reader.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "rig/system_skeletons.h"
#include "rig/unity_humanoid.h"
#include "test_support.h"

namespace animera {
namespace {

using test::Capture;
using test::TestData;

::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

const std::string kExample =
    "# A comment before the header is fine.\n"
    "animera-skeleton 1\n"
    "name HumanIK\n"
    "axes up=y,forward=z,hand=right,unit=cm\n"
    "joint Hips      -      offset 0 95 0   orient 0 0 90\n"
    "joint LeftUpLeg Hips   offset -6 -9 0  rotation 0 0 1 0   end 0 0 5\n";

TEST(Formats, PicksBvhByContent) {
  Result<CharacterFile> cmu = LoadCharacter(Capture("01_01.bvh"), SkeletonOnly());
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  EXPECT_EQ(cmu->skeleton.size(), 31u);
  EXPECT_EQ(cmu->skeleton.axes(), kBvhAxes);
  // The file's own channels come along, for writing BVH back in the same layout.
  ASSERT_EQ(cmu->channels.size(), 31u);
  EXPECT_EQ(cmu->channels[0].channels.size(), 6u);
  EXPECT_EQ(cmu->channels[1].channels[0], Channel::kZrotation);
  // A byte order mark, blank lines and indentation before HIERARCHY, and no MOTION section.
  Result<CharacterFile> loaded = LoadCharacter(TestData("formats/hierarchy_only.bvh"), SkeletonOnly());
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  const Skeleton& bare = loaded->skeleton;
  ASSERT_EQ(bare.size(), 2u);
  EXPECT_EQ(bare[1].name, "Spine");
  ASSERT_TRUE(bare[1].end_site.has_value());
  EXPECT_EQ(*bare[1].end_site, Vec3(0, 30, 0));
}

TEST(Formats, PicksNativeByContentWhateverTheName) {
  Result<CharacterFile> native = LoadCharacter(TestData("formats/humanoid.skel"), SkeletonOnly());
  ASSERT_TRUE(native.ok()) << native.message();
  EXPECT_EQ(native->skeleton.name(), "HumanIK");
  EXPECT_EQ(native->skeleton.size(), 6u);
  // A .skel file's channel orders become rotation-only BVH channels.
  ASSERT_EQ(native->channels.size(), 6u);
  EXPECT_EQ(native->channels[0].channels.size(), 3u);

  // The name does not decide: native content in a .bvh file is read as native, and the other way round.
  const std::string dir = ::testing::TempDir();
  const std::string native_path = dir + "/animera_skeleton_file_test_native.bvh";
  ASSERT_TRUE(WriteFile(native_path, kExample).ok());
  Result<CharacterFile> renamed = LoadCharacter(native_path, SkeletonOnly());
  ASSERT_TRUE(renamed.ok()) << renamed.message();
  EXPECT_EQ(renamed->skeleton.name(), "HumanIK");
  const std::string broken_path = dir + "/animera_skeleton_file_test_broken.skel";
  ASSERT_TRUE(WriteFile(broken_path, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n").ok());
  Result<CharacterFile> broken = LoadCharacter(broken_path, SkeletonOnly());
  ASSERT_FALSE(broken.ok());
  EXPECT_TRUE(Mentions(broken.message(), broken_path + ":4:"));
  EXPECT_TRUE(Mentions(broken.message(), "OFFSET"));
  std::filesystem::remove(native_path);
  std::filesystem::remove(broken_path);

  Result<CharacterFile> missing = LoadCharacter("/nonexistent/rig.skel", SkeletonOnly());
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Mentions(missing.message(), "/nonexistent/rig.skel"));
}

TEST(Formats, ClipsComeOnlyWhenAskedFor) {
  Result<CharacterFile> with = LoadCharacter(Capture("01_01.bvh"));
  ASSERT_TRUE(with.ok()) << with.message();
  EXPECT_EQ(with->format, "bvh");
  ASSERT_TRUE(with->motion.has_value());
  EXPECT_EQ(with->motion->frame_count(), 2752u);
  Result<CharacterFile> without = LoadCharacter(Capture("01_01.bvh"), SkeletonOnly());
  ASSERT_TRUE(without.ok());
  EXPECT_FALSE(without->motion.has_value());
  // A .skel file has no clip to give.
  Result<CharacterFile> skel = LoadCharacter(TestData("formats/humanoid.skel"));
  ASSERT_TRUE(skel.ok());
  EXPECT_EQ(skel->format, "skel");
  EXPECT_FALSE(skel->motion.has_value());
}

TEST(Formats, BuiltinCharactersLoadByName) {
  const std::vector<std::string> names = BuiltinCharacterNames();
  std::vector<std::string> want{"humanik", "ipi", "cmu", "unity"};
  std::map<std::string, Skeleton> from_rig{{"unity", UnityHumanoid()}};
  for (const SystemSkeleton& s : SystemSkeletons()) {
    want.emplace_back(s.name);
    from_rig.emplace(std::string(s.name), s.skeleton());
  }
  EXPECT_EQ(names, want);
  for (const std::string& name : names) {
    Result<CharacterFile> c = LoadCharacter(name, SkeletonOnly());
    ASSERT_TRUE(c.ok()) << name << ": " << c.message();
    const bool rig = from_rig.count(name) > 0;
    EXPECT_EQ(c->path, "built-in " + name + (name == "humanik" || rig ? ".skel" : ".bvh"));
    // The same joints as its source: the file in the source tree, or rig's skeleton (exactly).
    Skeleton source;
    if (rig) {
      source = from_rig.at(name);
      EXPECT_EQ(c->skeleton, source) << name;
    } else {
      Result<CharacterFile> file = LoadCharacter(test::BuiltinCharacter(c->path.substr(9)), SkeletonOnly());
      ASSERT_TRUE(file.ok()) << file.message();
      source = std::move(file->skeleton);
    }
    ASSERT_EQ(c->skeleton.size(), source.size());
    for (size_t j = 0; j < c->skeleton.size(); ++j) EXPECT_EQ(c->skeleton[j].name, source[j].name);
  }
  EXPECT_EQ(LoadCharacter("unity", SkeletonOnly())->skeleton.size(), 55u);
}

TEST(Formats, APathIsAlwaysAFile) {
  // Named like a built-in but written as a path: the file is read (here, it does not exist).
  const std::string dir = ::testing::TempDir();
  Result<CharacterFile> missing = LoadCharacter(dir + "/humanik", SkeletonOnly());
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Mentions(missing.message(), dir + "/humanik"));
  Result<CharacterFile> dotted = LoadCharacter("humanik.skel", SkeletonOnly());  // relative, with an extension
  EXPECT_FALSE(dotted.ok());
  // A bare name that is neither a file nor a built-in says which built-ins there are.
  Result<CharacterFile> unknown = LoadCharacter("nosuchcharacter", SkeletonOnly());
  ASSERT_FALSE(unknown.ok());
  EXPECT_TRUE(Mentions(unknown.message(), "humanik, ipi, cmu, unity"));
}

TEST(Formats, UnknownContentNamesTheFileAndTheFormats) {
  const std::string path = ::testing::TempDir() + "/animera_formats_test.dat";
  ASSERT_TRUE(WriteFile(path, "PK\x03\x04 a zip archive").ok());
  Result<CharacterFile> c = LoadCharacter(path, SkeletonOnly());
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(Mentions(c.message(), path));
  EXPECT_TRUE(Mentions(c.message(), "bvh, skel, gltf, fbx"));
  std::filesystem::remove(path);
  // The extension decides when the content says nothing: a broken .skel gets the .skel parser's error.
  Result<CharacterFile> skel = ParseCharacter("joint Hips - offset 0 0 0\n", "broken.skel", SkeletonOnly());
  ASSERT_FALSE(skel.ok());
  EXPECT_TRUE(Mentions(skel.message(), "broken.skel:1:"));
}

}  // namespace
}  // namespace animera
