// SPDX-License-Identifier: MIT
//
// The files the running viewer serves (viewer_harness.h): its page and three.js, the character files
// the configuration names, and the files a glTF names beside it; nothing else on disk.
#include <algorithm>
#include <cstdio>
#include <optional>
#include <string_view>

#include "io/glb.h"
#include "viewer_harness.h"

namespace animera::viewer {
namespace {

using namespace harness;

TEST(Viewer, ServesThePageAndThreeJsAndNothingElse) {
  Running r;
  ASSERT_TRUE(r.viewer);
  Connection c(r.viewer->address());
  const std::string head = c.Get("/");
  EXPECT_NE(head.find(" 200 "), std::string::npos) << head;
  EXPECT_NE(head.find("text/html"), std::string::npos) << head;
  const size_t at = head.find("content-length: ");
  ASSERT_NE(at, std::string::npos) << head;
  const std::string body = c.Body(std::stoul(head.substr(at + 16)));
  EXPECT_NE(body.find("/viewer.js"), std::string::npos);
  Connection three(r.viewer->address());
  EXPECT_NE(three.Get("/three/build/three.module.js").find(" 200 "), std::string::npos) << "libjs-three under /three/";
  Connection missing(r.viewer->address());
  EXPECT_NE(missing.Get("/config").find(" 404 "), std::string::npos);
  Connection climbing(r.viewer->address());
  const std::string escape = climbing.Get("/three/../../../../etc/passwd");
  EXPECT_EQ(escape.find(" 200 "), std::string::npos) << "a path out of the three.js directory: " << escape;
}

// A character file the configuration names is served by that name, read-only, and nothing else on
// disk is: not by a path, not by a path climbing out of it.
TEST(Viewer, ServesTheNamedCharacterFilesAndNothingElse) {
  const std::string path = ::testing::TempDir() + "viewer_test_hero.gltf";
  const std::string contents = R"({"asset":{"version":"2.0"}})";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fwrite(contents.data(), 1, contents.size(), f);
  std::fclose(f);
  ViewerOptions options;
  options.character_files = {{"hero", path}};
  options.stream_files = {{"mocap", path}};
  Running r(options);
  ASSERT_TRUE(r.viewer);
  Connection c(r.viewer->address());
  const std::string head = c.Get("/characters/hero");
  EXPECT_NE(head.find(" 200 "), std::string::npos) << head;
  const size_t at = head.find("content-length: ");
  ASSERT_NE(at, std::string::npos) << head;
  EXPECT_EQ(c.Body(std::stoul(head.substr(at + 16))), contents);
  Connection actor(r.viewer->address());
  EXPECT_NE(actor.Get("/streams/mocap").find(" 200 "), std::string::npos) << "the stream's source file";
  for (const std::string& other : std::vector<std::string>{"/characters/", "/characters/villain", "/characters/../../../etc/passwd", "/characters/%2e%2e/%2e%2e/etc/passwd",
                                  "/characters/" + path, "/characters//etc/passwd", "/characters/hero%00", "/streams/hero",
                                  "/characters/mocap", "/streams/../characters/hero/../../etc/passwd"}) {
    Connection refused(r.viewer->address());
    EXPECT_EQ(refused.Get(other).find(" 200 "), std::string::npos) << other;
  }
  std::remove(path.c_str());
}

// A glTF's buffers and images that are files beside it are served under its character's name, and only
// those, whether the glTF is a .gltf or the JSON chunk of a .glb or .vrm; a glTF that does not parse
// (or a .glb that is not one) is still served itself, with one line naming it.
TEST(Viewer, ServesTheFilesAGltfNamesBesideItAndNothingElse) {
  const std::string directory = ::testing::TempDir();
  const auto write = [&](const std::string& name, const std::string& contents) {
    std::FILE* f = std::fopen((directory + name).c_str(), "wb");
    ASSERT_NE(f, nullptr) << name;
    std::fwrite(contents.data(), 1, contents.size(), f);
    std::fclose(f);
  };
  const std::string buffer = std::string("\x01\x02\0\x03", 4), image = "a skin";
  write("viewer_test_beside.gltf", R"({"asset":{"version":"2.0"},"buffers":[{"uri":"viewer_test_beside.bin","byteLength":4},)"
                                   R"({"uri":"../viewer_test_beside.bin"},{"uri":"viewer_test_other.bin"}],"images":[{"uri":"viewer_test%20skin.png"}]})");
  write("viewer_test_beside.bin", buffer);
  write("viewer_test skin.png", image);
  write("viewer_test_other.bin", "named, but listed after a refused one");
  write("viewer_test_unlisted.bin", "beside, but named by no glTF");
  write("viewer_test_broken.gltf", R"({"buffers":[{"uri":"viewer_test_beside.bin"})");
  // A .glb and a .vrm read for their JSON chunk; a .glb that is not one is served, but nothing beside it.
  write("viewer_test_beside.glb", WriteGlb(R"({"asset":{"version":"2.0"},"buffers":[{"uri":"viewer_test_beside.bin","byteLength":4}]})", std::nullopt));
  write("viewer_test_beside.vrm", WriteGlb(R"({"asset":{"version":"2.0"},"images":[{"uri":"viewer_test%20skin.png"}]})", std::string_view("\0\0\0\0", 4)));
  write("viewer_test_fake.glb", R"({"asset":{"version":"2.0"},"buffers":[{"uri":"viewer_test_beside.bin","byteLength":4}]})");
  std::FILE* log = std::tmpfile();
  ASSERT_NE(log, nullptr);
  ViewerOptions options;
  options.character_files = {{"hero", directory + "viewer_test_beside.gltf"}, {"broken", directory + "viewer_test_broken.gltf"},
                             {"binary", directory + "viewer_test_beside.glb"}, {"avatar", directory + "viewer_test_beside.vrm"},
                             {"fake", directory + "viewer_test_fake.glb"}};
  options.stream_files = {{"mocap", directory + "viewer_test_beside.gltf"}};
  options.log = log;
  Running r(options);
  ASSERT_TRUE(r.viewer);
  for (const auto& [path, contents] : std::vector<std::pair<std::string, std::string>>{
           {"/characters/hero/viewer_test_beside.bin", buffer}, {"/characters/hero/viewer_test%20skin.png", image},
           {"/characters/hero/viewer_test_other.bin", "named, but listed after a refused one"}, {"/streams/mocap/viewer_test_beside.bin", buffer},
           {"/characters/binary/viewer_test_beside.bin", buffer}, {"/characters/avatar/viewer_test%20skin.png", image}}) {
    Connection c(r.viewer->address());
    const std::string head = c.Get(path);
    EXPECT_NE(head.find(" 200 "), std::string::npos) << path << ": " << head;
    const size_t at = head.find("content-length: ");
    ASSERT_NE(at, std::string::npos) << head;
    EXPECT_EQ(c.Body(std::stoul(head.substr(at + 16))), contents) << path;
  }
  for (const std::string& other : std::vector<std::string>{"/characters/hero/viewer_test_unlisted.bin", "/characters/hero/viewer_test_beside.gltf",
                                  "/characters/hero/", "/characters/hero/../hero/viewer_test_unlisted.bin", "/characters/hero/%2e%2e/viewer_test_beside.bin",
                                  "/characters/hero/viewer_test_beside.bin/x", "/characters/broken/viewer_test_beside.bin", "/characters/viewer_test_beside.bin",
                                  "/streams/hero/viewer_test_beside.bin", "/characters/fake/viewer_test_beside.bin",
                                  "/characters/binary/viewer_test%20skin.png"}) {
    Connection refused(r.viewer->address());
    EXPECT_EQ(refused.Get(other).find(" 200 "), std::string::npos) << other;
  }
  Connection broken(r.viewer->address());
  EXPECT_NE(broken.Get("/characters/broken").find(" 200 "), std::string::npos) << "the glTF that does not parse, itself";
  const std::string logged = test::ReadAndClose(log);
  EXPECT_EQ(std::count(logged.begin(), logged.end(), '\n'), 2) << logged;
  EXPECT_NE(logged.find(directory + "viewer_test_broken.gltf"), std::string::npos) << logged;
  EXPECT_NE(logged.find(directory + "viewer_test_fake.glb: not a .glb"), std::string::npos) << logged;
  for (const char* name : {"viewer_test_beside.gltf", "viewer_test_beside.bin", "viewer_test skin.png", "viewer_test_other.bin",
                           "viewer_test_unlisted.bin", "viewer_test_broken.gltf", "viewer_test_beside.glb", "viewer_test_beside.vrm",
                           "viewer_test_fake.glb"}) {
    std::remove((directory + name).c_str());
  }
}

}  // namespace
}  // namespace animera::viewer
