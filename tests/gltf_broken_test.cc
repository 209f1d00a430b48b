// SPDX-License-Identifier: MIT
//
// Broken glTF and VRM files, assimp-testmodels' and ones written here (gltf_reader.h): a clear error
// naming the file, node or accessor, never a crash.
#include "gltf_reader.h"

namespace animera {
namespace {

using namespace gltf_test;

// ---------------------------------------------------------------------------------------------------
// Broken files: a clear error naming the file, never a crash.

TEST(GltfBroken, AssimpsBrokenFilesFailNamingTheFile) {
  struct Case {
    std::string file;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"wrongTypes/badArray.gltf", ""},
      {"wrongTypes/badExtension.gltf", ""},
      {"wrongTypes/badNumber.gltf", ""},
      {"wrongTypes/badObject.gltf", ""},
      {"wrongTypes/badString.gltf", ""},
      {"wrongTypes/badUint.gltf", ""},
      {"IndexOutOfRange/IndexOutOfRange.gltf", "has no skin"},
      {"IndexOutOfRange/AllIndicesOutOfRange.gltf", "has no skin"},
      {"MissingBin/BoxTextured.gltf", "File not found"},
      {"RecursiveNodes/RecursiveNodes.gltf", "node 0 is its own ancestor (a cycle of children)"}};
  for (const Case& c : cases) {
    const std::string path = std::string(kAssimpGltf) + "/" + c.file;
    ASSERT_TRUE(std::filesystem::exists(path)) << path << " is missing: install Debian's assimp-testmodels";
    const Result<CharacterFile> file = LoadCharacter(path);
    ASSERT_FALSE(file.ok()) << path;
    EXPECT_EQ(file.message().rfind(path + ": ", 0), 0u) << file.message();
    EXPECT_TRUE(Contains(file.message(), c.says)) << file.message();
    RecordProperty(c.file, file.message());
  }
  const Result<CharacterFile> missing = LoadCharacter(std::string(kAssimpGltf) + "/MissingBin/BoxTextured.gltf");
  EXPECT_TRUE(Contains(missing.message(), "BoxTextured0.bin")) << missing.message();
}

// One skeleton, broken one way at a time.
TEST(GltfBroken, SyntheticFilesFailNamingTheNodeOrAccessor) {
  struct Case {
    std::string name;
    std::string json;
    std::string says;
  };
  std::vector<Case> cases;
  const std::string two = R"({"name":"a","children":[1]},{"name":"b","translation":[0,1,0]})";
  const auto with_ibm = [&](const std::vector<float>& ibm, const std::string& type, int component = 5126) {
    GltfWriter w;
    const int a = w.Add(ibm, type, component);
    return w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":)" + std::to_string(a) + "}");
  };
  const std::vector<float> good = InverseBinds({glm::dmat4(1.0), Translation(0, 1, 0)});
  std::vector<float> singular = good;
  for (int e = 0; e < 12; ++e) singular[16 + static_cast<size_t>(e)] = 0.0f;
  std::vector<float> nan = good;
  nan[16 + 13] = std::nanf("");
  std::vector<float> mirror = good;
  mirror[16] = -1.0f;
  cases.push_back({"singular bind matrix", with_ibm(singular, "MAT4"),
                   "inverse bind matrix of joint 'b' (node 1 'b') is singular"});
  cases.push_back(
      {"NaN bind matrix", with_ibm(nan, "MAT4"), "inverse bind matrix of joint 'b' (node 1 'b') is not finite"});
  cases.push_back(
      {"mirroring bind matrix", with_ibm(mirror, "MAT4"), "inverse bind matrix of joint 'b' (node 1 'b') mirrors"});
  cases.push_back({"bind matrices as VEC4", with_ibm(good, "VEC4"),
                   "accessor 0 (inverse bind matrices of skin 0): type is VEC4, expected MAT4"});
  cases.push_back({"bind matrices as shorts", with_ibm(good, "MAT4", 5123),
                   "accessor 0 (inverse bind matrices of skin 0): components are unsigned short, expected float"});
  cases.push_back(
      {"too few bind matrices", with_ibm(InverseBinds({glm::dmat4(1.0)}), "MAT4"), "holds 1 matrices for 2 joints"});
  cases.push_back({"joint out of range", GltfWriter().Json(two, R"({"joints":[0,7]})"),
                   "skin 0: joint 1 is node 7, out of range (the file has 2 nodes)"});
  cases.push_back(
      {"joint twice", GltfWriter().Json(two, R"({"joints":[0,1,1]})"), "node 1 'b' is listed twice as a joint"});
  cases.push_back({"no joints", GltfWriter().Json(two, R"({"joints":[]})"), "skin 0 has no joints"});
  cases.push_back({"no skin", GltfWriter().Json(two, ""), "has no skin: a character is the joints of a skin"});
  cases.push_back(
      {"cycle", GltfWriter().Json(R"({"name":"a","children":[1]},{"name":"b","children":[0]})", R"({"joints":[0,1]})"),
       "is its own ancestor"});
  cases.push_back({"two parents",
                   GltfWriter().Json(R"({"name":"a","children":[2]},{"name":"b","children":[2]},{"name":"c"})",
                                     R"({"joints":[2]})"),
                   "node 2 'c' is a child of both node 0 'a' and node 1 'b'"});
  cases.push_back({"child out of range", GltfWriter().Json(R"({"name":"a","children":[9]})", R"({"joints":[0]})"),
                   "node 0 'a': child 9 is out of range"});
  cases.push_back({"zero rotation", GltfWriter().Json(R"({"name":"a","rotation":[0,0,0,0]})", R"({"joints":[0]})"),
                   "node 0 'a': rotation (0 0 0 0) is not a unit quaternion"});
  cases.push_back({"negative scale", GltfWriter().Json(R"({"name":"a","scale":[1,-1,1]})", R"({"joints":[0]})"),
                   "node 0 'a': scale (1 -1 1) is zero or negative"});
  cases.push_back({"short matrix", GltfWriter().Json(R"({"name":"a","matrix":[1,0,0,0]})", R"({"joints":[0]})"),
                   "node 0 'a': matrix is a list of 4 numbers, not 16"});
  cases.push_back(
      {"projective matrix",
       GltfWriter().Json(R"({"name":"a","matrix":[1,0,0,0, 0,1,0,0, 0,0,1,1, 0,0,0,1]})", R"({"joints":[0]})"),
       "node 0 'a': matrix is not an affine transform"});
  cases.push_back({"string in a translation",
                   GltfWriter().Json(R"({"name":"a","translation":[0,"x",0]})", R"({"joints":[0]})"),
                   "node 0 'a': translation is a list of 1 numbers, not 3"});
  cases.push_back({"overflowing number",
                   GltfWriter().Json(R"({"name":"a","translation":[0,1e999,0]})", R"({"joints":[0]})"),
                   "TinyGLTF cannot read it: [json.exception.out_of_range.406] number overflow"});
  cases.push_back({"not JSON", "{\"asset\": {\"version\": \"2.0\"", "TinyGLTF cannot read it"});
  {
    GltfWriter w;
    const int a = w.Add(good, "MAT4");
    w.SetAccessor(a, R"({"bufferView":5,"componentType":5126,"count":2,"type":"MAT4"})");
    cases.push_back({"bufferView out of range", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "accessor 0 (inverse bind matrices of skin 0): bufferView 5 is out of range (the file has 1)"});
  }
  {
    GltfWriter w;
    const int a = w.Add(good, "MAT4");
    w.SetAccessor(a, R"({"bufferView":0,"componentType":5126,"count":3,"type":"MAT4"})");
    cases.push_back({"count past the view", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "3 elements of 64 bytes (64 apart) from byte 0 do not fit in bufferView 0 (128 bytes)"});
  }
  {
    GltfWriter w;
    w.Add(good, "MAT4");
    w.SetView(0, R"({"buffer":0,"byteOffset":64,"byteLength":128})");
    cases.push_back({"view past the buffer", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "bufferView 0 (bytes 64 to 192) runs past the end of buffer 0 (128 bytes)"});
  }
  {
    GltfWriter w;
    w.Add(good, "MAT4");
    w.SetAccessor(0, R"({"componentType":5126,"count":2,"type":"MAT4"})");
    cases.push_back({"accessor without data", w.Json(two, R"({"joints":[0,1],"inverseBindMatrices":0})"),
                     "has no bufferView (and is not sparse)"});
  }
  const auto animated = [&](const std::vector<float>& times, const std::vector<float>& values, const std::string& type,
                            const std::string& sampler_extra, int sampler = 0, int node = 1) {
    GltfWriter w;
    const int t = w.Add(times, "SCALAR");
    const int v = w.Add(values, type);
    const std::string animation = R"({"name":"wave","channels":[{"sampler":)" + std::to_string(sampler) +
                                  R"(,"target":{"node":)" + std::to_string(node) +
                                  R"(,"path":"rotation"}}],"samplers":[{"input":)" + std::to_string(t) +
                                  R"(,"output":)" + std::to_string(v) + sampler_extra + "}]}";
    return w.Json(two, R"({"joints":[0,1]})", animation);
  };
  cases.push_back({"sampler out of range", animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", "", 3),
                   "clip 'wave' channel 0: sampler 3 is out of range (the clip has 1)"});
  cases.push_back({"target out of range", animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", "", 0, 8),
                   "clip 'wave' channel 0: target node 8 is out of range"});
  cases.push_back({"rotation as VEC3", animated({0, 1}, {0, 0, 0, 1, 0, 0}, "VEC3", ""),
                   "accessor 1 (clip 'wave' sampler 0 (node 1 'b' rotation) output): type is VEC3, expected VEC4"});
  cases.push_back(
      {"times going back", animated({0, 1, 0.5f}, {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", ""),
       "clip 'wave' sampler 0 (node 1 'b' rotation): input accessor 0: key 2 time 0.5 comes before key 1's 1"});
  cases.push_back({"too few values", animated({0, 1}, {0, 0, 0, 1}, "VEC4", ""),
                   "clip 'wave' sampler 0 (node 1 'b' rotation): output accessor 1 has 1 values for 2 key times"});
  cases.push_back({"cubic with one value per key",
                   animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", R"(,"interpolation":"CUBICSPLINE")"),
                   "(CUBICSPLINE needs 3 per key)"});
  cases.push_back({"unknown interpolation",
                   animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 1}, "VEC4", R"(,"interpolation":"SMOOTH")"),
                   "clip 'wave' sampler 0 (node 1 'b' rotation): unknown interpolation 'SMOOTH'"});
  cases.push_back({"NaN key", animated({0, 1}, {0, 0, 0, 1, 0, std::nanf(""), 0, 1}, "VEC4", ""),
                   "accessor 1 (clip 'wave' sampler 0 (node 1 'b' rotation) output): element 1 is not finite"});
  cases.push_back(
      {"zero rotation key", animated({0, 1}, {0, 0, 0, 1, 0, 0, 0, 0}, "VEC4", ""), "rotation key 1 is zero"});
  for (const Case& c : cases) {
    const Result<CharacterFile> file = Parse(c.json);
    ASSERT_FALSE(file.ok()) << c.name;
    EXPECT_EQ(file.message().rfind("synthetic.gltf: ", 0), 0u) << c.name << ": " << file.message();
    EXPECT_TRUE(Contains(file.message(), c.says)) << c.name << ": " << file.message();
  }
}

// A file's JSON nested 20 000 deep in a node's extras (40 KB) overflowed the stack inside TinyGLTF, which
// follows extras by recursion: the reader measures the nesting first, in .gltf and .glb alike.
TEST(GltfBroken, JsonNestedTwentyThousandDeepIsRefusedNamingTheFile) {
  const auto nested = [](size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); };
  const auto file = [&](size_t depth) {
    return GltfWriter().Json(R"({"name":"a","extras":)" + nested(depth) + "}", R"({"joints":[0]})");
  };
  const Result<CharacterFile> deep = Parse(file(20000));
  ASSERT_FALSE(deep.ok());
  EXPECT_EQ(deep.message(), "synthetic.gltf: its JSON nests arrays and objects more than 512 deep; a glTF file is "
                            "read to at most that depth");
  const Result<CharacterFile> glb = ParseCharacter(WriteGlb(file(20000), std::nullopt), "synthetic.glb");
  ASSERT_FALSE(glb.ok());
  EXPECT_TRUE(Contains(glb.message(), "synthetic.glb: its JSON nests arrays and objects more than 512 deep"));
  // At the bound (the file, its nodes and the node are three more levels) the file still loads.
  const Result<CharacterFile> at_bound = Parse(file(kMaxJsonDepth - 3));
  EXPECT_TRUE(at_bound.ok()) << at_bound.message();
  EXPECT_FALSE(Parse(file(kMaxJsonDepth - 2)).ok());
}

TEST(GltfBroken, JsonWhoseTreeWouldPassTheLoadLimitIsRefused) {
  // 100 000 numbers in a node's extras: a tree of 19.2 MB and more by json_depth.h's measure.
  std::string numbers = "[0";
  for (int i = 1; i < 100000; ++i) numbers += ",0";
  const std::string json = GltfWriter().Json(R"({"name":"a","extras":)" + numbers + "]}", R"({"joints":[0]})");
  LoadOptions options;
  EXPECT_TRUE(Parse(json, options).ok());
  options.limits.bytes = 16 << 20;
  const Result<CharacterFile> refused = Parse(json, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(Contains(refused.message(), "synthetic.gltf: its JSON of " + std::to_string(json.size()) + " bytes holds "))
      << refused.message();
  EXPECT_TRUE(Contains(refused.message(), "more than the load limit of 16 MiB (ANIMERA_MAX_LOAD_MB raises it"));
  // A long string costs its bytes, not a value per byte: a megabyte of it passes the same limit.
  const std::string text =
      GltfWriter().Json(R"({"name":"a","extras":")" + std::string(1 << 20, 'x') + R"("})", R"({"joints":[0]})");
  const Result<CharacterFile> string = Parse(text, options);
  EXPECT_TRUE(string.ok()) << string.message();
}

TEST(MeasureJson, CountsBracketsOutsideStringsOnly) {
  EXPECT_EQ(MeasureJson("").depth, 0u);
  EXPECT_EQ(MeasureJson("1").depth, 0u);
  EXPECT_EQ(MeasureJson(R"({"a":[1,{"b":[]}]})").depth, 4u);
  EXPECT_EQ(MeasureJson(R"({"a":"[[[{{{"})").depth, 1u);
  EXPECT_EQ(MeasureJson(R"({"a\"[[":"\\",  "b":[[]]})").depth, 3u);  // an escaped quote ends no string
  EXPECT_EQ(MeasureJson(R"([[]] [[[]]])").depth, 3u);
  EXPECT_EQ(MeasureJson("]]][[").depth, 2u);  // a stray close bracket never goes below zero
  EXPECT_EQ(MeasureJson(std::string(1000, '['), 10).depth, 11u);  // counting stops past `stop`
}

TEST(MeasureJson, CountsValuesBySeparatorsAndOpenings) {
  EXPECT_EQ(MeasureJson(R"({"a":[1,2,3],"b":"x,y:z"})").values, 7u);  // { [ : , , , :
  EXPECT_EQ(MeasureJson("[]").values, 1u);
  EXPECT_EQ(MeasureJson(R"("a,b,c")").values, 0u);
}

// A node's name may be a megabyte long: a message shows its first bytes, never the whole of it.
TEST(GltfBroken, AHugeNodeNameIsCutInTheMessage) {
  const std::string huge(1 << 20, 'n');
  const Result<CharacterFile> file =
      Parse(GltfWriter().Json(R"({"name":")" + huge + R"(","rotation":[0,0,0,0]})", R"({"joints":[0]})"));
  ASSERT_FALSE(file.ok());
  EXPECT_TRUE(Contains(file.message(), "node 0 " + QuotedName(huge) + ": rotation (0 0 0 0)")) << file.message().substr(0, 300);
  EXPECT_LT(file.message().size(), 400u);
}

// Cut short anywhere and with bytes changed at random, a VRM gives an error or a character, never a
// crash (run under the sanitizer build too).
TEST(GltfBroken, CutAndCorruptedVrmsNeverCrash) {
  const std::string bytes = ReadBytes(Vrm(0));
  size_t failed = 0, read = 0;
  for (size_t size = 0; size < bytes.size(); size += 1 + size / 3) {
    const Result<CharacterFile> file = ParseCharacter(std::string_view(bytes).substr(0, size), "cut.vrm");
    if (file.ok()) {
      ++read;
    } else {
      ++failed;
      EXPECT_EQ(file.message().rfind("cut.vrm: ", 0), 0u) << file.message();
    }
  }
  EXPECT_GT(failed, 10u);
  std::mt19937 random(20261215);
  const auto json_length = [&] {
    uint32_t n;
    std::memcpy(&n, bytes.data() + 12, 4);
    return static_cast<size_t>(n);
  }();
  for (int round = 0; round < 300; ++round) {
    std::string changed = bytes;
    // Mostly in the JSON chunk, where a changed digit moves an index or a length; some in the data.
    for (int k = 0; k < 4; ++k) {
      const size_t at = round % 3 == 0 ? random() % changed.size() : 20 + random() % json_length;
      changed[at] = static_cast<char>(round % 2 == 0 ? '0' + random() % 10 : random() % 256);
    }
    const Result<CharacterFile> file = ParseCharacter(changed, "changed.vrm");
    if (file.ok()) {
      ++read;
      EXPECT_FALSE(file->skeleton.empty());
    } else {
      EXPECT_EQ(file.message().rfind("changed.vrm: ", 0), 0u) << file.message();
    }
  }
  RecordProperty("read", std::to_string(read));
}

}  // namespace
}  // namespace animera
