// SPDX-License-Identifier: MIT
//
// Google Benchmark program for character files, each case beside its speed of light in the same run.
//
// Writes: a long retargeted clip in each output format, against memcpy of the glTF file's bytes. The
// clip is CMU 01_01 retargeted onto the built-in HumanIK, its 2752 frames looped to 10 000 (22 joints,
// 220 000 rotation keys, 3.5 MB of them).
//
// Loads: a synthetic 100-joint character with a 10 000-frame clip (1 000 000 rotation keys) as .glb and
// as FBX, each read through the format registry with its clip and without it, against reading the
// file's bytes. The files are made at start-up and removed at exit: the .glb by our writer
// (io/gltf_writer.h), the FBX by assimp's exporter from that .glb (assimp's glTF importer, then
// Assimp::Exporter, ASCII FBX: see kFbxExportFormat); a file that does not read back as 100 joints and
// 10 000 frames makes its cases fail with what it read. Memory of one load, outside the timed loop, as
// counters: `heap_allocated` (bytes operator new handed out during the load, freed or not),
// `heap_peak` (the most bytes held at once above what was held before it), `result_heap` (what the
// loaded CharacterFile keeps) and `rss_peak` (VmHWM after the load minus VmRSS before it, after
// malloc_trim and with the high-water mark reset through /proc/self/clear_refs; -1 where that is
// refused). The heap counters see C++ allocation only (this program replaces operator new); malloc
// called directly (by C code inside the libraries) shows in rss_peak alone.
//
//   ANIMERA_CAPTURE_DIR  where 01_01.bvh is (default /usr/share/assimp/models/BVH, Debian's
//                        assimp-testmodels); ANIMERA_AVATAR the glTF the "into a file" case writes into
//                        (default castle-game-engine-doc's fps_game avatar); ANIMERA_IO_BENCH_DIR where
//                        the load cases' files are made and left (default: a temporary directory).
//
// Compare the ratios, not the absolute times (bench/README.md).
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <unistd.h>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include "base/text_reader.h"
#include "io/bvh.h"
#include "io/csv.h"
#include "io/formats.h"
#include "io/gltf_writer.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"
#include "synthetic_rig.h"

// --- Heap accounting: every operator new and delete of the program --------------------------------------

namespace {
std::atomic<int64_t> g_heap_live{0}, g_heap_peak{0};
std::atomic<uint64_t> g_heap_total{0};

void* Counted(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  const auto n = static_cast<int64_t>(malloc_usable_size(p));
  g_heap_total.fetch_add(static_cast<uint64_t>(n), std::memory_order_relaxed);
  const int64_t live = g_heap_live.fetch_add(n, std::memory_order_relaxed) + n;
  int64_t peak = g_heap_peak.load(std::memory_order_relaxed);
  while (live > peak && !g_heap_peak.compare_exchange_weak(peak, live, std::memory_order_relaxed)) {
  }
  return p;
}
void Uncounted(void* p) {
  if (p == nullptr) return;
  g_heap_live.fetch_sub(static_cast<int64_t>(malloc_usable_size(p)), std::memory_order_relaxed);
  std::free(p);
}
}  // namespace

// Not inlined: GCC would otherwise see free() meet operator new and warn of a mismatch.
[[gnu::noinline]] void* operator new(std::size_t size) { return Counted(std::malloc(size ? size : 1)); }
[[gnu::noinline]] void* operator new[](std::size_t size) { return operator new(size); }
[[gnu::noinline]] void* operator new(std::size_t size, std::align_val_t align) {
  const std::size_t a = static_cast<std::size_t>(align);
  return Counted(std::aligned_alloc(a, (size + a - 1) / a * a));
}
[[gnu::noinline]] void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
[[gnu::noinline]] void operator delete(void* p) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete(void* p, std::align_val_t) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete[](void* p, std::align_val_t) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t, std::align_val_t) noexcept { Uncounted(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { Uncounted(p); }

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

// --- Loads -------------------------------------------------------------------------------------------

constexpr size_t kLoadJoints = 100;
// assimp's FBX exporter always writes TimeMode 11 (24 frames a second), which the reader samples at, so
// the clip is made at that rate.
constexpr double kFbxExportFps = 24;
// ASCII FBX: assimp 5.2's binary FBX exporter ("fbx") writes files its own reader, the one ours is built
// on, rejects ("FBX-Tokenize (offset 0x1ef) block offset is out of range").
constexpr const char* kFbxExportFormat = "fbxa";

// A clip that moves every joint of `skeleton` differently in every frame: a swing about a per-joint
// axis, and the root walking forward.
Motion SyntheticMotion(const Skeleton& skeleton, size_t frames) {
  Motion m;
  m.frame_time = 1.0 / kFbxExportFps;
  m.joint_count = skeleton.size();
  m.rotations.reserve(frames * skeleton.size());
  m.root_positions.reserve(frames);
  for (size_t f = 0; f < frames; ++f) {
    for (size_t j = 0; j < skeleton.size(); ++j) {
      const double jd = static_cast<double>(j), fd = static_cast<double>(f);
      const glm::dvec3 axis = glm::normalize(glm::dvec3(std::sin(jd), std::cos(jd), 0.5));
      const glm::dquat swing = glm::angleAxis(0.6 * std::sin(0.05 * fd + 0.7 * jd), axis);
      m.rotations.push_back(FromGlm(ToGlmD(skeleton[j].rest_rotation) * swing));
    }
    const float ff = static_cast<float>(f);
    m.root_positions.push_back(Vec3(20.0f * std::sin(0.01f * ff), 90.0f, 0.5f * ff));
  }
  return m;
}

struct LoadFile {
  std::string path;
  std::string problem;  // why the file cannot be benchmarked; empty when it reads back whole
  uint64_t bytes = 0;
};

struct LoadInputs {
  std::filesystem::path dir;
  bool keep = false;  // ANIMERA_IO_BENCH_DIR was given
  LoadFile glb, fbx;
  ~LoadInputs() {
    std::error_code ignored;
    if (!dir.empty() && !keep) std::filesystem::remove_all(dir, ignored);
  }
};

// Reads `file` back through the registry and says what is wrong if it is not 100 joints and 10 000 frames.
void Check(LoadFile& file) {
  if (!file.problem.empty()) return;
  std::error_code error;
  file.bytes = std::filesystem::file_size(file.path, error);
  Result<CharacterFile> back = LoadCharacter(file.path);
  if (!back) {
    file.problem = back.message();
  } else if (back->skeleton.size() != kLoadJoints || !back->motion || back->motion->frame_count() != kFrames) {
    file.problem = file.path + " reads back as " + std::to_string(back->skeleton.size()) + " joints and " +
                   std::to_string(back->motion ? back->motion->frame_count() : 0) + " frames";
  }
  if (!file.problem.empty()) std::fprintf(stderr, "io_bench: %s\n", file.problem.c_str());
}

const LoadInputs& TheLoadInputs() {
  static const LoadInputs inputs = [] {
    LoadInputs in;
    const std::string given = Env("ANIMERA_IO_BENCH_DIR", "");
    in.keep = !given.empty();
    in.dir = in.keep ? std::filesystem::path(given)
                     : std::filesystem::temp_directory_path() / ("animera_io_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(in.dir);
    in.glb.path = (in.dir / "synthetic100.glb").string();
    in.fbx.path = (in.dir / "synthetic100.fbx").string();
    const Skeleton skeleton = MakeSyntheticPair(kLoadJoints, 7).source;
    const Motion motion = SyntheticMotion(skeleton, kFrames);
    GltfWriteOptions options;
    options.animation_name = "synthetic";
    if (Result<GltfReport> written = SaveGltf(in.glb.path, skeleton, &motion, options); !written) {
      in.glb.problem = written.message();
      in.fbx.problem = "no .glb to make it from";
    }
    Check(in.glb);
    if (in.fbx.problem.empty()) {
      Assimp::Importer importer;
      std::unique_ptr<aiScene> scene;
      if (importer.ReadFile(in.glb.path, 0) != nullptr) scene.reset(importer.GetOrphanedScene());
      Assimp::Exporter exporter;
      if (scene == nullptr) {
        in.fbx.problem = "assimp cannot read " + in.glb.path + ": " + importer.GetErrorString();
      } else {
        // A glTF scene of one root node comes in with that node as assimp's root, which the FBX exporter
        // writes as FBX's implicit RootNode, dropping its transform and keys: the root joint would be
        // lost. So the joints go below a root of their own.
        auto* root = new aiNode("RootNode");
        root->mNumChildren = 1;
        root->mChildren = new aiNode*[1]{scene->mRootNode};
        scene->mRootNode->mParent = root;
        scene->mRootNode = root;
        // assimp 5.2's exporter writes key times as if they were seconds whatever mTicksPerSecond says
        // (glTF's importer counts milliseconds), and the take's end as whole seconds (assimp issue
        // 4556): so keys go in seconds, on the exporter's 24 fps grid, and the take gets no end, which
        // makes the importer take the keys' own span.
        for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
          aiAnimation& take = *scene->mAnimations[a];
          const double per_second = take.mTicksPerSecond > 0 ? take.mTicksPerSecond : 1.0;
          const auto to_seconds = [&](auto* keys, unsigned count) {
            for (unsigned k = 0; k < count; ++k) {
              keys[k].mTime = std::round(keys[k].mTime / per_second * kFbxExportFps) / kFbxExportFps;
            }
          };
          for (unsigned c = 0; c < take.mNumChannels; ++c) {
            aiNodeAnim& channel = *take.mChannels[c];
            to_seconds(channel.mPositionKeys, channel.mNumPositionKeys);
            to_seconds(channel.mRotationKeys, channel.mNumRotationKeys);
            to_seconds(channel.mScalingKeys, channel.mNumScalingKeys);
          }
          take.mTicksPerSecond = 1;
          take.mDuration = 0;
        }
        if (exporter.Export(scene.get(), kFbxExportFormat, in.fbx.path) != AI_SUCCESS) {
          in.fbx.problem = "assimp cannot write " + in.fbx.path + ": " + exporter.GetErrorString();
        }
      }
    }
    Check(in.fbx);
    return in;
  }();
  return inputs;
}

int64_t StatusKb(const char* field) {
  std::ifstream status("/proc/self/status");
  const std::string prefix = std::string(field) + ":";
  for (std::string line; std::getline(status, line);) {
    if (line.rfind(prefix, 0) == 0) return std::strtoll(line.c_str() + prefix.size(), nullptr, 10);
  }
  return -1;
}

// Resets VmHWM to the current RSS (Linux 4.0 and later).
bool ResetPeakRss() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.flush();
  return clear.good();
}

// One load's memory, as counters of `state`.
template <class Load>
void MeasureLoad(benchmark::State& state, Load load) {
  // Free memory goes back to the system first, so the resident set before is what is live, and the
  // load's peak is not hidden in pages earlier loads left behind.
  malloc_trim(0);
  const bool rss = ResetPeakRss();
  const int64_t rss_before = StatusKb("VmRSS");
  const int64_t live_before = g_heap_live.load();
  const uint64_t total_before = g_heap_total.load();
  g_heap_peak.store(live_before);
  std::optional<CharacterFile> file = load();
  const int64_t held = g_heap_live.load() - live_before;
  const int64_t rss_peak = rss && rss_before >= 0 ? (StatusKb("VmHWM") - rss_before) * 1024 : -1;
  state.counters["heap_allocated"] = static_cast<double>(g_heap_total.load() - total_before);
  state.counters["heap_peak"] = static_cast<double>(g_heap_peak.load() - live_before);
  state.counters["result_heap"] = static_cast<double>(held);
  state.counters["rss_peak"] = static_cast<double>(rss_peak);
  if (file) {
    state.counters["joints"] = static_cast<double>(file->skeleton.size());
    state.counters["frames"] = static_cast<double>(file->motion ? file->motion->frame_count() : 0);
  }
}

void Load(benchmark::State& state, const LoadFile& file, const LoadOptions& options) {
  if (!file.problem.empty()) return state.SkipWithError(file.problem.c_str());
  MeasureLoad(state, [&]() -> std::optional<CharacterFile> {
    Result<CharacterFile> c = LoadCharacter(file.path, options);
    if (!c) return std::nullopt;
    return std::move(*c);
  });
  for (auto _ : state) {
    Result<CharacterFile> c = LoadCharacter(file.path, options);
    if (!c) return state.SkipWithError(c.message().c_str());
    benchmark::DoNotOptimize(c->skeleton.size());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * file.bytes));
  state.counters["file_bytes"] = static_cast<double>(file.bytes);
}

void BM_LoadGlb(benchmark::State& state) { Load(state, TheLoadInputs().glb, LoadOptions{}); }
BENCHMARK(BM_LoadGlb)->Unit(benchmark::kMillisecond);
void BM_LoadGlbSkeletonOnly(benchmark::State& state) { Load(state, TheLoadInputs().glb, SkeletonOnly()); }
BENCHMARK(BM_LoadGlbSkeletonOnly)->Unit(benchmark::kMillisecond);
void BM_LoadFbx(benchmark::State& state) { Load(state, TheLoadInputs().fbx, LoadOptions{}); }
BENCHMARK(BM_LoadFbx)->Unit(benchmark::kMillisecond);
void BM_LoadFbxSkeletonOnly(benchmark::State& state) { Load(state, TheLoadInputs().fbx, SkeletonOnly()); }
BENCHMARK(BM_LoadFbxSkeletonOnly)->Unit(benchmark::kMillisecond);

// The speed of light for a load: reading the file's bytes into memory (the page cache holds them).
void ReadBytes(benchmark::State& state, const LoadFile& file) {
  if (!file.problem.empty()) return state.SkipWithError(file.problem.c_str());
  for (auto _ : state) {
    Result<std::string> bytes = ReadFile(file.path);
    if (!bytes) return state.SkipWithError(bytes.message().c_str());
    benchmark::DoNotOptimize(bytes->data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * file.bytes));
  state.counters["file_bytes"] = static_cast<double>(file.bytes);
}
void BM_ReadGlbBytes(benchmark::State& state) { ReadBytes(state, TheLoadInputs().glb); }
BENCHMARK(BM_ReadGlbBytes)->Unit(benchmark::kMillisecond);
void BM_ReadFbxBytes(benchmark::State& state) { ReadBytes(state, TheLoadInputs().fbx); }
BENCHMARK(BM_ReadFbxBytes)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace animera::bench

BENCHMARK_MAIN();
