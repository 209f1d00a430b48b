// SPDX-License-Identifier: MIT
#include "kernel_competitors.h"

#include <chrono>
#include <cstring>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>

#include "glm_view.h"
#include "kernel/block_view.h"
#include "kernel/retarget_job.h"
#include "synthetic_rig.h"

namespace animera::bench {
namespace {

glm::mat4 Local(const Vec3& offset, const glm::quat& q) {
  return glm::translate(glm::mat4(1.0f), offset) * glm::mat4_cast(q);
}

}  // namespace

KernelBenchRig MakeKernelBenchRig(size_t joints, Isa isa, uint32_t seed) {
  SyntheticPair pair = MakeSyntheticPair(joints, seed);
  std::mt19937 rng(seed + 1);
  const std::vector<int>& parents = pair.parents;
  KernelBenchRig r;
  r.source = std::move(pair.source);
  r.target = std::move(pair.target);
  JointMap map;
  for (size_t i = 0; i < joints; ++i) map.source_of_target.push_back(static_cast<int>(i));
  RetargetOptions options;
  options.align_rest_pose = false;  // naive does not align; all variants compute the same rotations
  options.isa = isa;
  r.rig = std::move(BuildRetarget(r.source, r.target, map, options).value());
  std::normal_distribution<double> n(0.0, 1.0);
  for (size_t i = 0; i < joints; ++i) r.pose.push_back(FromGlm(glm::normalize(glm::dquat(n(rng), n(rng), n(rng), n(rng)))));

  r.source_parent = parents;
  r.target_parent = parents;
  r.source_of_target = map.source_of_target;
  for (size_t i = 0; i < joints; ++i) {
    r.source_offset.push_back(r.source[i].offset);
    const glm::mat4 sl = Local(r.source[i].offset, ToGlm(r.source[i].rest_rotation));
    const glm::mat4 tl = Local(r.target[i].offset, ToGlm(r.target[i].rest_rotation));
    r.source_rest_world.push_back(parents[i] < 0 ? sl : r.source_rest_world[parents[i]] * sl);
    r.target_rest_world.push_back(parents[i] < 0 ? tl : r.target_rest_world[parents[i]] * tl);
    r.target_rest_local.push_back(tl);
  }
  // The glm variant gets the rig's own A and C, unpacked from the SIMD blocks.
  const RetargetTable& t = r.rig.table;
  const uint32_t w = t.lane_width, lanes = w / 4;
  r.a.resize(joints);
  r.c.resize(joints);
  r.read.resize(joints);
  for (uint32_t b = 0; b < t.block_count; ++b) {
    const float* k = t.coefficients.data() + static_cast<size_t>(b) * 8 * w;
    for (uint32_t p = 0; p < w; ++p) {
      const size_t j = static_cast<size_t>(b) * w + lanes * (p % 4) + p / 4;
      if (j >= joints) continue;
      r.a[j] = glm::quat(k[3 * w + p], k[0 * w + p], k[1 * w + p], k[2 * w + p]);
      r.c[j] = glm::quat(k[7 * w + p], k[4 * w + p], k[5 * w + p], k[6 * w + p]);
      r.read[j] = t.gather[static_cast<size_t>(b) * w + p];
    }
  }
  return r;
}

void RetargetNaive(const KernelBenchRig& r, std::span<const Quat> source, std::span<Quat> target, NaiveScratch& s) {
  const size_t ns = source.size(), nt = target.size();
  s.source_world.resize(ns);
  s.target_world.resize(nt);
  for (size_t i = 0; i < ns; ++i) {
    const glm::mat4 local = Local(r.source_offset[i], ToGlm(source[i]));
    s.source_world[i] = r.source_parent[i] < 0 ? local : s.source_world[r.source_parent[i]] * local;
  }
  for (size_t j = 0; j < nt; ++j) {
    const int p = r.target_parent[j];
    const int m = r.source_of_target[j];
    if (m >= 0) {
      const glm::mat4 delta = s.source_world[m] * glm::inverse(r.source_rest_world[m]);
      s.target_world[j] = delta * r.target_rest_world[j];
    } else {
      s.target_world[j] = p < 0 ? r.target_rest_local[j] : s.target_world[p] * r.target_rest_local[j];
    }
    const glm::mat4 local = p < 0 ? s.target_world[j] : glm::inverse(s.target_world[p]) * s.target_world[j];
    target[j] = FromGlm(glm::quat_cast(glm::mat3(local)));
  }
}

void RetargetGlm(const KernelBenchRig& r, std::span<const Quat> source, std::span<Quat> target) {
  static_assert(sizeof(glm::quat) == sizeof(Quat));
#if defined(ANIMERA_HAVE_X86_SIMD)
  // The rig was built for a supported ISA, so its GLM loop runs here too.
  const Isa isa = r.rig.table.isa;
  if (isa == Isa::kAvx2 || isa == Isa::kAvx512) {
    const GlmView view{reinterpret_cast<const float*>(r.a.data()), reinterpret_cast<const float*>(r.c.data()),
                       r.read.data(), target.size()};
    const float* in = reinterpret_cast<const float*>(source.data());
    float* out = reinterpret_cast<float*>(target.data());
    if (isa == Isa::kAvx512) {
      RetargetGlmAvx512(view, in, out);
    } else {
      RetargetGlmAvx2(view, in, out);
    }
    return;
  }
#endif
  // The baseline x86-64 build, as the scalar kernel backend is.
  const glm::quat* in = reinterpret_cast<const glm::quat*>(source.data());  // same x,y,z,w layout
  glm::quat* out = reinterpret_cast<glm::quat*>(target.data());
  for (size_t j = 0; j < target.size(); ++j) out[j] = r.a[j] * in[r.read[j]] * r.c[j];
}

void RetargetKernel(const KernelBenchRig& r, std::span<const Quat> source, std::span<Quat> target) {
  RetargetJob{&r.rig.table, source, Vec3(0.0f), target, nullptr}.Run();
}

void CopyMemcpy(std::span<const Quat> source, std::span<Quat> target) {
  std::memcpy(static_cast<void*>(target.data()), source.data(), std::min(source.size_bytes(), target.size_bytes()));
}

FmaProbe FmaProbeFor(Isa isa) {
  FmaProbe probe;
  probe.chains = FmaChainsScalar;
#if defined(ANIMERA_HAVE_X86_SIMD)
  if (isa == Isa::kAvx512) probe.chains = FmaChainsAvx512;
  if (isa == Isa::kAvx2) probe.chains = FmaChainsAvx2;
#endif
  // Each vector operation of the probe covers as many lanes as the probe's own width.
  probe.lanes = isa == Isa::kAvx512 ? 16 : isa == Isa::kAvx2 ? 8 : 4;
  return probe;
}

double FmaProbe::NsPerJoint(double ns_per_run) const {
  const double ns_per_operation = ns_per_run / static_cast<double>(kRounds * 12);
  return kFmaOpsPerJoint * ns_per_operation / lanes;
}

}  // namespace animera::bench
