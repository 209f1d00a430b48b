// SPDX-License-Identifier: MIT
//
// The files beside a glTF that the viewer serves (viewer/gltf_references.h): relative file references
// kept, percent-decoded; everything that is not a file beside the glTF left out.
#include "viewer/gltf_references.h"

#include <gtest/gtest.h>

namespace animera::viewer {
namespace {

TEST(GltfFileReferences, KeepsRelativeFilesDecodedAndLeavesOutTheRest) {
  const Result<std::vector<std::string>> files = GltfFileReferences(R"({
    "asset": {"version": "2.0"},
    "buffers": [
      {"uri": "hero.bin", "byteLength": 4},
      {"uri": "data:application/octet-stream;base64,AAAA", "byteLength": 3},
      {"uri": "/etc/passwd"}, {"uri": "file:///etc/passwd"}, {"uri": "http://elsewhere.example/x.bin"},
      {"uri": "C:/x.bin"}, {"uri": "//elsewhere.example/x.bin"},
      {"uri": "../secret.bin"}, {"uri": "parts/../../secret.bin"}, {"uri": "%2e%2e/secret.bin"}, {"uri": "parts/%2E%2E/x.bin"},
      {"uri": "parts\\x.bin"}, {"uri": "parts%5cx.bin"}, {"uri": "x%00.bin"}, {"uri": "x%2.bin"}, {"uri": "x%zz.bin"},
      {"uri": "parts//x.bin"}, {"uri": ""}, {"uri": 7}, {"byteLength": 4}, "not an object",
      {"uri": "parts/more%20hero.bin"}, {"uri": "./hero.bin"}, {"uri": "hero%2ebin"}
    ],
    "images": [{"uri": "skin%20%C3%A9t%C3%A9.png"}, {"uri": "data:image/png;base64,AAAA"}, {"bufferView": 0}, {"uri": "./tex/./a.png"}]
  })");
  ASSERT_TRUE(files) << files.message();
  // In order, each once: "./hero.bin" and "hero%2ebin" are hero.bin again.
  EXPECT_EQ(*files, (std::vector<std::string>{"hero.bin", "parts/more hero.bin", "skin \xC3\xA9t\xC3\xA9.png", "tex/a.png"}));
}

TEST(GltfFileReferences, AFileThatIsNotAGltfsJsonIsAnError) {
  EXPECT_FALSE(GltfFileReferences(R"({"buffers": [{"uri": "hero.bin"})"));
  EXPECT_FALSE(GltfFileReferences("glTF\x02"));
  EXPECT_FALSE(GltfFileReferences("[]"));
  EXPECT_TRUE(GltfFileReferences(R"({"asset": {"version": "2.0"}})"));
}

}  // namespace
}  // namespace animera::viewer
