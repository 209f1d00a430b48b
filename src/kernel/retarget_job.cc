// SPDX-License-Identifier: MIT
#include "kernel/retarget_job.h"

#include <bit>
#include <cstdint>

namespace animera {
namespace {

Quat Mirror(const RetargetTable& table, Quat q) {
  if (!table.mirror) return q;
  auto flip = [](float v, uint32_t sign) { return std::bit_cast<float>(std::bit_cast<uint32_t>(v) ^ sign); };
  return Quat{flip(q.x, table.mirror_sign[0]), flip(q.y, table.mirror_sign[1]), flip(q.z, table.mirror_sign[2]), q.w};
}

void RunBlocks(const RetargetTable& table, const Quat* source, Quat* target) {
  const BlockView view = table.View();
  const float* in = reinterpret_cast<const float*>(source);
  float* out = reinterpret_cast<float*>(target);
  switch (table.isa) {
#if defined(ANIMERA_HAVE_X86_SIMD)
    case Isa::kAvx512: RunBlocksAvx512(view, in, out); return;
    case Isa::kAvx2: RunBlocksAvx2(view, in, out); return;
#endif
    default: RunBlocksScalar(view, in, out); return;
  }
}

}  // namespace

bool RetargetJob::Validate() const {
  if (table == nullptr) return false;
  if (source.size() != table->source_joint_count || target.size() != table->target_joint_count) return false;
  // Blocks read sources while writing targets; overlapping spans would feed results back in.
  const auto* s = reinterpret_cast<const char*>(source.data());
  const auto* t = reinterpret_cast<const char*>(target.data());
  if (!source.empty() && !target.empty() && s < t + target.size_bytes() && t < s + source.size_bytes()) return false;
  // A table built for another ISA is refused rather than run on instructions the CPU may lack.
  return IsaSupported(table->isa);
}

bool RetargetJob::Run() const {
  if (!Validate()) return false;
  const RetargetTable& r = *table;

  RunBlocks(r, source.data(), target.data());

  for (const ChainJoint& chain : r.chains) {
    Quat k = kIdentityQuat;
    for (uint32_t i = 0; i < chain.count; ++i) k = k * Mirror(r, source[r.chain_sources[chain.first + i]]);
    target[chain.target] = chain.a * k * chain.c;
  }

  if (target_root_translation != nullptr && r.root.target_joint >= 0) {
    // Forward kinematics for translation only, along the few joints from the source root to its hips.
    Vec3 position = r.root.mirror_scale * source_root_translation;
    Quat rotation = kIdentityQuat;
    for (const RootMotion::Step& step : r.root.path) {
      rotation = rotation * Mirror(r, source[step.source_joint]);
      position += Rotate(rotation, step.offset);
    }
    *target_root_translation = r.root.linear * position + r.root.constant;
  }
  return true;
}

}  // namespace animera
