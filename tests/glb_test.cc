// SPDX-License-Identifier: MIT
//
// The GLB container (io/glb.h) on its own: what it writes reads back, byte for byte and through
// TinyGLTF (a reader we did not write), and a cut or overlong chunk is an error naming the file, which
// the glTF reader and writer give before TinyGLTF sees the bytes.
#include "io/glb.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include "base/text_reader.h"
#include "io/formats.h"
#include "io/gltf_writer.h"

namespace animera {
namespace {

uint32_t U32At(const std::string& bytes, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

void PutU32(std::string& bytes, size_t at, uint32_t v) { std::memcpy(bytes.data() + at, &v, 4); }

// A glTF document with one 5-byte buffer, the BIN chunk's: 13 bytes of JSON need 3 of padding, 5 of
// data 3 more.
const std::string kJson = R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":5}]})";
const std::string kBin("\x01\x02\x03\x04\x05", 5);

TEST(Glb, WritesTheHeaderAndPaddedChunksAndReadsThemBack) {
  const std::string glb = WriteGlb(kJson, kBin);
  const size_t json_padded = (kJson.size() + 3) / 4 * 4;
  ASSERT_EQ(glb.size(), 12 + 8 + json_padded + 8 + 8);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_EQ(U32At(glb, 4), 2u);
  EXPECT_EQ(U32At(glb, 8), glb.size());
  EXPECT_EQ(U32At(glb, 12), json_padded);
  EXPECT_EQ(glb.substr(16, 4), "JSON");
  EXPECT_EQ(glb.substr(20 + kJson.size(), json_padded - kJson.size()), std::string(json_padded - kJson.size(), ' '));
  EXPECT_EQ(U32At(glb, 20 + json_padded), 8u);
  EXPECT_EQ(glb.substr(24 + json_padded, 4), std::string("BIN\0", 4));
  EXPECT_EQ(glb.substr(28 + json_padded), kBin + std::string(3, '\0'));

  ASSERT_TRUE(IsGlb(glb));
  Result<GlbChunks> chunks = ReadGlb(glb, "round.glb");
  ASSERT_TRUE(chunks.ok()) << chunks.message();
  EXPECT_EQ(chunks->json, kJson + std::string(json_padded - kJson.size(), ' '));
  ASSERT_TRUE(chunks->bin.has_value());
  EXPECT_EQ(*chunks->bin, kBin + std::string(3, '\0'));

  const std::string without = WriteGlb(kJson, std::nullopt);
  EXPECT_EQ(without.size(), 12 + 8 + json_padded);
  Result<GlbChunks> json_only = ReadGlb(without, "json_only.glb");
  ASSERT_TRUE(json_only.ok()) << json_only.message();
  EXPECT_FALSE(json_only->bin.has_value());
}

TEST(Glb, TinyGltfReadsWhatItWrites) {
  const std::string glb = WriteGlb(kJson, kBin);
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &error, &warning, reinterpret_cast<const unsigned char*>(glb.data()),
                                          static_cast<unsigned>(glb.size())))
      << error;
  EXPECT_EQ(warning, "");
  ASSERT_EQ(model.buffers.size(), 1u);
  EXPECT_EQ(std::string(model.buffers[0].data.begin(), model.buffers[0].data.end()), kBin);
}

TEST(Glb, ACutOrOverlongChunkIsAnErrorNamingTheFile) {
  const std::string glb = WriteGlb(kJson, kBin);
  const size_t json_padded = (kJson.size() + 3) / 4 * 4;
  const auto message = [](const std::string& bytes) {
    Result<GlbChunks> read = ReadGlb(bytes, "broken.glb");
    return read.ok() ? std::string("(read)") : read.message();
  };
  // Cut: the header's length is more than the file.
  const std::string cut = message(glb.substr(0, glb.size() - 1));
  EXPECT_NE(cut.find("broken.glb: truncated"), std::string::npos) << cut;
  // A JSON chunk longer than the file, and a BIN chunk that would end 4 bytes past it.
  std::string long_json = glb;
  PutU32(long_json, 12, static_cast<uint32_t>(glb.size()));
  const std::string json_error = message(long_json);
  EXPECT_NE(json_error.find("broken.glb: its JSON chunk"), std::string::npos) << json_error;
  EXPECT_NE(json_error.find("runs past the end"), std::string::npos) << json_error;
  std::string long_bin = glb;
  PutU32(long_bin, 20 + json_padded, 12);
  const std::string bin_error = message(long_bin);
  EXPECT_NE(bin_error.find("broken.glb: its BIN chunk of 12 bytes"), std::string::npos) << bin_error;
  // A first chunk that is not JSON, and bytes that are no GLB at all.
  std::string not_json = glb;
  not_json.replace(16, 4, std::string("BIN\0", 4));
  EXPECT_NE(message(not_json).find("broken.glb: a .glb whose first chunk is not JSON"), std::string::npos);
  EXPECT_NE(message("glTF").find("broken.glb"), std::string::npos);
  EXPECT_FALSE(IsGlb(kJson));
  EXPECT_NE(message(kJson).find("broken.glb: not a .glb"), std::string::npos);
}

TEST(Glb, TheGltfReaderAndWriterRefuseABinChunkPastTheEndBeforeTinyGltfReadsIt) {
  // TinyGLTF 2.7 checks a BIN chunk's length without the chunk's own 8-byte header: a chunk claiming
  // the 8 bytes after the file would have it read them. The container is checked first, and the
  // error names the chunk (TinyGLTF alone would read the file, then find no skin in it).
  const std::string json = R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":16}]})";
  std::string glb = WriteGlb(json, std::string(8, '\7'));
  const size_t bin_length_at = 20 + (json.size() + 3) / 4 * 4;
  PutU32(glb, bin_length_at, 16);
  Result<CharacterFile> read = ParseCharacter(glb, "past.glb");
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.message().find("past.glb: its BIN chunk of 16 bytes"), std::string::npos) << read.message();

  const std::string path = ::testing::TempDir() + "/animera_glb_past.glb";
  ASSERT_TRUE(WriteFile(path, glb).ok());
  Result<CharacterFile> humanik = LoadCharacter("humanik", SkeletonOnly());
  ASSERT_TRUE(humanik.ok()) << humanik.message();
  GltfWriteOptions options;
  options.base_file = path;
  Result<GltfBytes> written = FormatGltf(humanik->skeleton, nullptr, options);
  ASSERT_FALSE(written.ok());
  EXPECT_NE(written.message().find(path + ": its BIN chunk of 16 bytes"), std::string::npos) << written.message();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace animera
