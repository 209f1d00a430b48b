// SPDX-License-Identifier: MIT
//
// FBX characters through the registry (io/scene.h, fbx_harness.h): recognising FBX, assimp's own test
// models, broken files, and the limits measured before assimp reads a file. The hand-written rig with pivots:
// fbx_pivots_test.cc; the Blender FBX of the avatar against its glTF: fbx_blender_test.cc.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "base/text_reader.h"
#include "io/fbx_budget.h"
#include "math/axes.h"
#include "fbx_harness.h"

// assimp 5.2's ASCII FBX parser leaks what it had parsed when a file ends early (a cut file, one
// FbxBroken.ATruncatedFileIsAnErrorNamingIt reads; a program of five lines calling Importer::ReadFileFromMemory
// shows the same). The leak is assimp's own, allocated and lost inside libassimp, so under the sanitizer
// build this test binary tells LeakSanitizer to ignore leaks allocated there, and only there.
#if defined(__SANITIZE_ADDRESS__)
extern "C" const char* __lsan_default_suppressions() { return "leak:libassimp.so\n"; }
#endif

namespace animera {
namespace {

using namespace fbx_harness;

// --- Recognising FBX ---------------------------------------------------------------------------------------

TEST(FbxRecognise, BinaryAndAsciiHeaders) {
  EXPECT_TRUE(IsFbx(std::string("Kaydara FBX Binary  \0\x1a\0", 23)));
  EXPECT_TRUE(IsFbx("; FBX 7.4.0 project file\n; ---\nFBXHeaderExtension:  {\n"));
  EXPECT_TRUE(IsFbx("\xEF\xBB\xBF\r\n; FBX 6.1.0 project file\n"));
  EXPECT_TRUE(IsFbx("; written by hand\n\nFBXHeaderExtension:  {\n\tFBXVersion: 7400\n}\n"));
  EXPECT_TRUE(IsFbx("FBXHeaderExtension:  {\n"));
  EXPECT_FALSE(IsFbx("Kaydara FBX Binary"));  // the magic is 21 bytes, with its two spaces and NUL
  EXPECT_FALSE(IsFbx("HIERARCHY\nROOT Hips\n"));
  EXPECT_FALSE(IsFbx("{\"asset\": {\"version\": \"2.0\"}} ; FBX"));
  EXPECT_FALSE(IsFbx("; a comment\njoint Hips - offset 0 0 0\nFBXHeaderExtension"));
  EXPECT_FALSE(IsFbx(""));
}

TEST(FbxRecognise, TheRegistryPicksFbxByContentWhateverTheName) {
  Result<std::string> bytes = ReadFile(Pivots());
  ASSERT_TRUE(bytes) << bytes.message();
  Result<CharacterFile> file = ParseCharacter(*bytes, "rig.txt", SkeletonOnly());
  ASSERT_TRUE(file) << file.message();
  EXPECT_EQ(file->format, "fbx");
  EXPECT_EQ(file->skeleton.size(), 4u);
  EXPECT_FALSE(file->motion.has_value());
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Wave", "Still"}));
}

// --- assimp's test models --------------------------------------------------------------------------------------

TEST(FbxAssimpModels, HuesitosIsABlenderArmatureWithOneTake) {
  const std::string path = AssimpFbx("huesitos.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_TRUE(file) << file.message();
  EXPECT_EQ(file->format, "fbx");
  ExpectWellFormed(file->skeleton);
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 9u);
  // The armature object (scale 100, turned to Y up) is folded into the top bone.
  EXPECT_EQ(s[0].name, "Bone");
  EXPECT_EQ(s.Find("Armature"), -1);
  EXPECT_EQ(s.axes(), (AxisConvention{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 100.0}));
  // Offsets are in centimetres: Bone.001 is 0.705 Blender units (metres) above Bone.
  EXPECT_NEAR(s[s.Find("Bone.001")].offset.y, 70.501, 1e-3);
  // Blender's leaf bones ("Bone.006_end") are end sites, not joints.
  EXPECT_EQ(s.Find("Bone.006_end"), -1);
  EXPECT_TRUE(s[s.Find("Bone.006")].end_site.has_value());
  EXPECT_TRUE(s[s.Find("Bone.008")].end_site.has_value());
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Armature|Action"}));
  ExpectMotionShape(*file, 40, 25.0);
  ExpectTakeMatchesAssimpKeys(path, *file, 0);
}

TEST(FbxAssimpModels, AnimationWithSkeletonHasTwoTopBonesUnderTheArmature) {
  const std::string path = AssimpFbx("animation_with_skeleton.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_TRUE(file) << file.message();
  ExpectWellFormed(file->skeleton);
  const Skeleton& s = file->skeleton;
  ASSERT_EQ(s.size(), 15u);
  // Two chains (Bone..., Bone.007...): their common ancestor, Blender's armature object, is the root.
  EXPECT_EQ(s[0].name, "Armature");
  EXPECT_EQ(s[s.Find("Bone")].parent, 0);
  EXPECT_EQ(s[s.Find("Bone.007")].parent, 0);
  // Its one take was saved with Bone.005 posed: the rest pose is the bind pose, and the warning says so.
  EXPECT_TRUE(Mentions(AllWarnings(*file), "node pose differs from the bind pose at 1 joint (Bone.005)"));
  EXPECT_EQ(file->clips, (std::vector<std::string>{"Armature|ArmatureAction"}));
  ExpectMotionShape(*file, 21, 24.0);
  ExpectTakeMatchesAssimpKeys(path, *file, 0);
}

TEST(FbxAssimpModels, EveryFileLoadsOrSaysWhyNamingIt) {
  std::vector<std::string> loaded;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(AssimpFbxDir())) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (!entry.is_regular_file() || ext != ".fbx") continue;
    const std::string path = entry.path().string();
    SCOPED_TRACE(path);
    Result<CharacterFile> file = LoadCharacter(path);
    if (file) {
      ExpectWellFormed(file->skeleton);
      loaded.push_back(entry.path().filename().string());
    } else {
      EXPECT_EQ(file.message().rfind(path + ": ", 0), 0u) << file.message();
    }
  }
  std::sort(loaded.begin(), loaded.end());
  EXPECT_EQ(loaded, (std::vector<std::string>{"animation_with_skeleton.fbx", "huesitos.fbx"}));
}

TEST(FbxAssimpModels, ASceneWithoutBonesOrTakesIsNoCharacter) {
  const std::string path = AssimpFbx("spider.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), path + ": no skeleton"));
  EXPECT_TRUE(Mentions(file.message(), "19 meshes, 0 takes"));
}

TEST(FbxAssimpModels, AFileAssimpCannotReadSaysSo) {
  const std::string path = AssimpFbx("transparentTest.fbx");
  Result<CharacterFile> file = LoadCharacter(path);
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), path + ": assimp cannot read it as FBX: "));
}

// --- Broken input --------------------------------------------------------------------------------------------

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / name).string();
}

Result<CharacterFile> LoadBytes(const std::string& bytes, const std::string& name) {
  const std::string path = TempPath(name);
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  return LoadCharacter(path);
}

TEST(FbxBroken, ATruncatedFileIsAnErrorNamingIt) {
  Result<std::string> bytes = ReadFile(Avatar());
  ASSERT_TRUE(bytes);
  for (size_t keep : {size_t{21}, size_t{27}, size_t{100}, bytes->size() / 3, bytes->size() / 2, bytes->size() - 200}) {
    SCOPED_TRACE(keep);
    Result<CharacterFile> file = LoadBytes(bytes->substr(0, keep), "cut.fbx");
    ASSERT_FALSE(file) << "a cut file loaded";
    EXPECT_TRUE(Mentions(file.message(), TempPath("cut.fbx") + ": ")) << file.message();
  }
  Result<std::string> ascii = ReadFile(Pivots());
  ASSERT_TRUE(ascii);
  Result<CharacterFile> cut = LoadBytes(ascii->substr(0, ascii->size() / 2), "cut_ascii.fbx");
  ASSERT_FALSE(cut);
  EXPECT_TRUE(Mentions(cut.message(), TempPath("cut_ascii.fbx") + ": "));
}

TEST(FbxBroken, RandomBytesNamedFbxAreAnError) {
  std::mt19937 random(7);
  for (int round = 0; round < 20; ++round) {
    std::string bytes(1 + random() % 4096, '\0');
    for (char& c : bytes) c = static_cast<char>(random());
    if (round % 2 == 1) bytes = std::string("Kaydara FBX Binary  \0", 21) + bytes;  // past the magic, garbage
    Result<CharacterFile> file = LoadBytes(bytes, "noise.fbx");
    ASSERT_FALSE(file) << "round " << round;
    EXPECT_TRUE(Mentions(file.message(), TempPath("noise.fbx") + ": "));
  }
  Result<CharacterFile> empty = LoadBytes("", "empty.fbx");
  ASSERT_FALSE(empty);
  EXPECT_TRUE(Mentions(empty.message(), TempPath("empty.fbx") + ": "));
}

// pivots.fbx with the first `from` replaced by `to`.
std::string PivotsWith(const std::string& from, const std::string& to) {
  Result<std::string> bytes = ReadFile(Pivots());
  EXPECT_TRUE(bytes);
  std::string text = bytes ? *bytes : std::string();
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(FbxBroken, AnAssertionInsideAssimpIsTheFilesErrorNotAnAbort) {
  // Hips' translation curve connected to a component that is not X, Y or Z: assimp 5.2 drops the curve,
  // then trips its own assertion (!inputs.empty()), which Debian's build (assertions on) turns into
  // std::abort() unless io/scene.cc's handler makes it an error.
  const std::string text = PivotsWith("C: \"OP\",505,504, \"d|X\"", "C: \"OP\",505,504, \"d|W\"");
  Result<CharacterFile> file = LoadBytes(text, "assert.fbx");
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), TempPath("assert.fbx") + ": assimp cannot read it as FBX: assimp's check '!inputs.empty()' failed"));
}

TEST(FbxBroken, NotFiniteTransformsAndKeysAreErrorsNamingTheNode) {
  Result<std::string> bytes = ReadFile(Pivots());
  ASSERT_TRUE(bytes);
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = *bytes;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return text;
  };
  // Spine's Lcl Translation overflows to infinity. (assimp drops a NaN transform component itself, as if
  // it were zero: NaN fails its "is this component there" test.)
  const std::string spine = "P: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",0,0,10";
  Result<CharacterFile> file =
      LoadBytes(replaced(spine, "P: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",0,0,1e999"), "inf_node.fbx");
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), TempPath("inf_node.fbx") + ": node 'Spine': its Translation is not finite"));

  // A NaN in a bone's offset (inverse bind) matrix.
  Result<CharacterFile> offset = LoadBytes(replaced("a: 0.43301270189221935,0,0.24999999999999994", "a: nan,0,0.24999999999999994"),
                                           "nan_offset.fbx");
  ASSERT_FALSE(offset);
  EXPECT_TRUE(Mentions(offset.message(), TempPath("nan_offset.fbx") + ": bone 'Hips': its offset (inverse bind) matrix in mesh 'Body' is not finite"));

  // A NaN key in Hips' translation: the take is refused, naming it and the node; the skeleton alone still
  // loads. (A NaN or infinite Euler angle never gets here: assimp reads it as no turn.)
  Result<CharacterFile> moved = LoadBytes(replaced("a: 40,50", "a: 40,nan"), "nan_key.fbx");
  ASSERT_FALSE(moved);
  EXPECT_TRUE(Mentions(moved.message(), TempPath("nan_key.fbx") + ": take 'Wave': node 'Hips': a key is not finite"));
  Result<CharacterFile> skeleton = LoadCharacter(TempPath("nan_key.fbx"), SkeletonOnly());
  EXPECT_TRUE(skeleton) << skeleton.message();
}

// --- Limits: what a file may make assimp allocate, measured before assimp reads it (io/fbx_budget.h) ---------------

// The first array property of the record `name` in a binary FBX 7.4 (32-bit record headers): the offset
// of its type byte, found by the name's length byte and bytes; its element count follows the type.
size_t ArrayOf(const std::string& bytes, const std::string& name) {
  const size_t at = bytes.find(static_cast<char>(name.size()) + name);
  return at == std::string::npos ? at : at + 1 + name.size();
}

void SetCount(std::string& bytes, size_t array, uint32_t count) { std::memcpy(&bytes[array + 1], &count, 4); }

TEST(FbxLimits, ACompressedArrayDeclaringMillionsOfElementsIsRefusedBeforeAssimpAllocatesThem) {
  Result<std::string> bytes = ReadFile(Avatar());
  ASSERT_TRUE(bytes);
  const size_t vertices = ArrayOf(*bytes, "Vertices");
  ASSERT_NE(vertices, std::string::npos);
  ASSERT_EQ((*bytes)[vertices], 'd');
  ASSERT_EQ((*bytes)[vertices + 5], 1) << "the avatar's vertices are a compressed array";
  // 2^24 doubles (128 MiB) against a limit of 64 MiB.
  std::string raised = *bytes;
  SetCount(raised, vertices, 1u << 24);
  LoadOptions options;
  options.limits.bytes = 64 << 20;
  Result<CharacterFile> file = ParseCharacter(raised, "raised.fbx", options);
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), "raised.fbx: reading it would take more than the load limit of 64.0 MiB: its "
                                       "arrays decode to at least 128."));
  EXPECT_TRUE(Mentions(file.message(), "(the largest, 'Vertices' at byte " + std::to_string(vertices - 21) +
                                           ", 128.0 MiB)"));
  EXPECT_TRUE(Mentions(file.message(), "ANIMERA_MAX_LOAD_MB raises the limit"));
  // 2^26 doubles are the default limit of 512 MiB by themselves, and the file has other arrays.
  SetCount(raised, vertices, 1u << 26);
  Result<CharacterFile> by_default = ParseCharacter(raised, "raised.fbx");
  ASSERT_FALSE(by_default);
  EXPECT_TRUE(Mentions(by_default.message(), "more than the load limit of 512.0 MiB"));
  // The file as it is fits a limit of 2 MiB: its arrays decode to about a megabyte.
  options.limits.bytes = 2 << 20;
  Result<CharacterFile> avatar = ParseCharacter(*bytes, "avatar.fbx", options);
  EXPECT_TRUE(avatar) << avatar.message();
}

TEST(FbxLimits, AnAsciiArrayIsCountedByItsDeclaredLength) {
  const std::string text = PivotsWith("KeyTime: *2 {", "KeyTime: *268435456 {");
  Result<CharacterFile> file = ParseCharacter(text, "long.fbx");
  ASSERT_FALSE(file);
  EXPECT_TRUE(Mentions(file.message(), "long.fbx: reading it would take more than the load limit of 512.0 MiB"));
  EXPECT_TRUE(Mentions(file.message(), "(the largest, 'KeyTime' at byte " + std::to_string(text.find("KeyTime: *268435456")) +
                                           ", 2048.0 MiB)"));
}

// A rotation curve that turns 1e23 degrees between two keys made assimp's converter add a key per 180
// degrees: 3 GB and more than a minute. Measured first, it is refused at once.
TEST(FbxLimits, ACurveTurningAHugeAngleIsRefusedByTheKeysItWouldMake) {
  const auto with_turn = [](const std::string& degrees) { return PivotsWith("a: 10,40\n", "a: 10," + degrees + "\n"); };
  Result<CharacterFile> huge = ParseCharacter(with_turn("1e23"), "turn.fbx");
  ASSERT_FALSE(huge);
  EXPECT_TRUE(Mentions(huge.message(), "turn.fbx: reading it would take more than the load limit of 512.0 MiB"));
  EXPECT_TRUE(Mentions(huge.message(), "keys (80 bytes each)"));
  // 1.8e7 degrees make 100 000 keys, 8 MB: refused under a limit of 4 MiB, read under the default.
  LoadOptions options;
  options.limits.bytes = 4 << 20;
  Result<CharacterFile> small_limit = ParseCharacter(with_turn("1.8e7"), "turn.fbx", options);
  ASSERT_FALSE(small_limit);
  EXPECT_TRUE(Mentions(small_limit.message(), "its takes make at least 100"));
  Result<CharacterFile> read = ParseCharacter(with_turn("1.8e7"), "turn.fbx");
  EXPECT_TRUE(read) << read.message();
}

TEST(FbxLimits, EveryFbxFileAssimpShipsMeasuresUnder64MiB) {
  for (const auto& entry : std::filesystem::recursive_directory_iterator(AssimpFbxDir())) {
    if (!entry.is_regular_file()) continue;
    Result<std::string> bytes = ReadFile(entry.path().string());
    ASSERT_TRUE(bytes);
    const fbx::FbxCost cost = fbx::MeasureFbx(*bytes, LoadLimits{}.bytes);
    EXPECT_LT(cost.bytes(), uint64_t{64} << 20) << entry.path();
  }
}

}  // namespace
}  // namespace animera
