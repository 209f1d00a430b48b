// SPDX-License-Identifier: MIT
//
// Google Benchmark program for character files: writing a long retargeted clip in each output format,
// against memcpy of the glTF file's bytes (the speed of light for producing them) in the same run. The
// clip is CMU 01_01 retargeted onto the built-in HumanIK, its 2752 frames looped to 10 000 (22 joints,
// 220 000 rotation keys, 3.5 MB of them). Compare the ratios, not the absolute times (bench/README.md).
//
//   ANIMERA_CAPTURE_DIR  where 01_01.bvh is (default /usr/share/assimp/models/BVH, Debian's
//                        assimp-testmodels); ANIMERA_AVATAR the glTF the "into a file" case writes into
//                        (default castle-game-engine-doc's fps_game avatar).
//
// Load cases (the glTF/VRM and FBX readers) belong here too, beside the writes: one BM_ function each,
// registered with BENCHMARK like these.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "io/bvh.h"
#include "io/csv.h"
#include "io/formats.h"
#include "io/gltf_writer.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"

namespace animera::bench {
namespace {

constexpr size_t kFrames = 10'000;

std::string Env(const char* name, const char* fallback) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0' ? value : fallback;
}

struct Clip {
  Skeleton target;
  Motion motion;
  std::string avatar;  // a skinned glTF to write into; empty when it cannot be read
  Skeleton avatar_skeleton;
  Motion avatar_motion;
  bool ok = false;
};

// The source's frames repeated until there are `frames`, then retargeted onto `target`.
Motion LoopedRetarget(const CharacterFile& source, const Skeleton& target, size_t frames) {
  const Motion& once = *source.motion;
  Motion looped;
  looped.frame_time = once.frame_time;
  looped.joint_count = once.joint_count;
  looped.rotations.reserve(frames * once.joint_count);
  looped.root_positions.reserve(frames);
  for (size_t f = 0; f < frames; ++f) {
    const std::span<const Quat> frame = once.Frame(f % once.frame_count());
    looped.rotations.insert(looped.rotations.end(), frame.begin(), frame.end());
    looped.root_positions.push_back(once.root_positions[f % once.frame_count()]);
  }
  Result<Retarget> rig = BuildRetarget(source.skeleton, target, AutoJointMap(source.skeleton, target));
  if (!rig) {
    std::fprintf(stderr, "io_bench: %s\n", rig.message().c_str());
    return {};
  }
  return RetargetClip(*rig, looped);
}

const Clip& TheClip() {
  static const Clip clip = [] {
    Clip c;
    const std::string capture = Env("ANIMERA_CAPTURE_DIR", "/usr/share/assimp/models/BVH") + "/01_01.bvh";
    Result<CharacterFile> source = LoadCharacter(capture);
    Result<CharacterFile> target = LoadCharacter("humanik", SkeletonOnly());
    if (!source || !target) {
      std::fprintf(stderr, "io_bench: %s\n", (!source ? source : target).message().c_str());
      return c;
    }
    c.target = target->skeleton;
    c.motion = LoopedRetarget(*source, c.target, kFrames);
    c.ok = c.motion.frame_count() == kFrames;
    const std::string avatar =
        Env("ANIMERA_AVATAR", "/usr/share/doc/castle-game-engine-doc/examples/fps_game/data/avatar/avatar.gltf");
    if (Result<CharacterFile> a = LoadCharacter(avatar, SkeletonOnly()); a) {
      c.avatar = avatar;
      c.avatar_skeleton = a->skeleton;
      c.avatar_motion = LoopedRetarget(*source, c.avatar_skeleton, kFrames);
    }
    return c;
  }();
  return clip;
}

void Report(benchmark::State& state, size_t bytes) {
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes));
  state.counters["bytes"] = static_cast<double>(bytes);
  state.counters["keys"] = static_cast<double>(TheClip().motion.rotations.size());
}

void BM_WriteGlb(benchmark::State& state) {
  const Clip& c = TheClip();
  if (!c.ok) return state.SkipWithError("no clip (see stderr)");
  size_t bytes = 0;
  GltfWriteOptions options;
  options.animation_name = "01_01";
  for (auto _ : state) {
    Result<GltfBytes> out = FormatGltf(c.target, &c.motion, options);
    bytes = out->bytes.size();
    benchmark::DoNotOptimize(out->bytes.data());
  }
  Report(state, bytes);
}
BENCHMARK(BM_WriteGlb)->Unit(benchmark::kMillisecond);

void BM_WriteGltfJson(benchmark::State& state) {
  const Clip& c = TheClip();
  if (!c.ok) return state.SkipWithError("no clip (see stderr)");
  size_t bytes = 0;
  GltfWriteOptions options;
  options.container = GltfContainer::kJson;
  for (auto _ : state) {
    Result<GltfBytes> out = FormatGltf(c.target, &c.motion, options);
    bytes = out->bytes.size();
    benchmark::DoNotOptimize(out->bytes.data());
  }
  Report(state, bytes);
}
BENCHMARK(BM_WriteGltfJson)->Unit(benchmark::kMillisecond);

// Into castle's avatar (17 joints, 3 meshes, 5 clips, a 700 KB .gltf): reading the file again is part of
// the write.
void BM_WriteGlbIntoAvatar(benchmark::State& state) {
  const Clip& c = TheClip();
  if (c.avatar.empty()) return state.SkipWithError("no avatar (set ANIMERA_AVATAR)");
  size_t bytes = 0;
  GltfWriteOptions options;
  options.base_file = c.avatar;
  for (auto _ : state) {
    Result<GltfBytes> out = FormatGltf(c.avatar_skeleton, &c.avatar_motion, options);
    bytes = out->bytes.size();
    benchmark::DoNotOptimize(out->bytes.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes));
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_WriteGlbIntoAvatar)->Unit(benchmark::kMillisecond);

void BM_WriteBvh(benchmark::State& state) {
  const Clip& c = TheClip();
  if (!c.ok) return state.SkipWithError("no clip (see stderr)");
  size_t bytes = 0;
  for (auto _ : state) {
    const std::string out = FormatBvh(c.target, c.motion);
    bytes = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  Report(state, bytes);
}
BENCHMARK(BM_WriteBvh)->Unit(benchmark::kMillisecond);

void BM_WriteCsv(benchmark::State& state) {
  const Clip& c = TheClip();
  if (!c.ok) return state.SkipWithError("no clip (see stderr)");
  size_t bytes = 0;
  for (auto _ : state) {
    const std::string out = FormatRetargetCsv(c.target, c.motion);
    bytes = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  Report(state, bytes);
}
BENCHMARK(BM_WriteCsv)->Unit(benchmark::kMillisecond);

// The speed of light: copying as many bytes as the .glb holds into a fresh buffer (the writers also
// allocate theirs each time).
void BM_MemcpyGlbBytes(benchmark::State& state) {
  const Clip& c = TheClip();
  if (!c.ok) return state.SkipWithError("no clip (see stderr)");
  const std::string glb = FormatGltf(c.target, &c.motion, GltfWriteOptions{})->bytes;
  for (auto _ : state) {
    std::string copy(glb.size(), '\0');
    std::memcpy(copy.data(), glb.data(), glb.size());
    benchmark::DoNotOptimize(copy.data());
  }
  Report(state, glb.size());
}
BENCHMARK(BM_MemcpyGlbBytes)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace animera::bench

BENCHMARK_MAIN();
