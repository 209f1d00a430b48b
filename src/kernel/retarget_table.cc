// SPDX-License-Identifier: MIT
#include "kernel/retarget_table.h"

#include <algorithm>

namespace animera {

RetargetTable PackRetargetTable(Isa isa, uint32_t source_joint_count, std::span<const JointPlan> plans,
                      const uint32_t* mirror_sign) {
  RetargetTable table;
  table.isa = isa;
  table.lane_width = LaneWidth(isa);
  table.source_joint_count = source_joint_count;
  table.target_joint_count = static_cast<uint32_t>(plans.size());
  if (mirror_sign != nullptr) {
    table.mirror = true;
    std::copy(mirror_sign, mirror_sign + 3, table.mirror_sign);
  }

  bool any_direct = false;
  for (uint32_t j = 0; j < plans.size(); ++j) {
    const JointPlan& plan = plans[j];
    if (plan.sources.size() == 1) {
      any_direct = true;
      continue;
    }
    // Not one source: the blocks compute garbage for this joint and the chain pass overwrites it.
    ChainJoint chain{j, static_cast<uint32_t>(table.chain_sources.size()),
                     static_cast<uint32_t>(plan.sources.size()), plan.a, plan.c};
    if (plan.sources.empty()) chain.a = plan.a * plan.c, chain.c = kIdentityQuat;
    table.chain_sources.insert(table.chain_sources.end(), plan.sources.begin(), plan.sources.end());
    table.chains.push_back(chain);
  }

  const uint32_t w = table.lane_width, lanes = w / 4;
  const size_t n = plans.size();
  table.block_count = any_direct ? static_cast<uint32_t>((n + w - 1) / w) : 0;
  table.coefficients.assign(static_cast<size_t>(table.block_count) * 8 * w, 0.0f);
  table.gather.assign(static_cast<size_t>(table.block_count) * w, 0);
  for (uint32_t b = 0; b < table.block_count; ++b) {
    float* k = table.coefficients.data() + static_cast<size_t>(b) * 8 * w;
    for (uint32_t p = 0; p < w; ++p) {
      const size_t j = static_cast<size_t>(b) * w + lanes * (p % 4) + p / 4;  // see kernel/block_view.h
      const bool direct = j < n && plans[j].sources.size() == 1;
      const Quat a = direct ? plans[j].a : kIdentityQuat, c = direct ? plans[j].c : kIdentityQuat;
      table.gather[static_cast<size_t>(b) * w + p] = direct ? plans[j].sources[0] : 0;
      const float values[8] = {a.x, a.y, a.z, a.w, c.x, c.y, c.z, c.w};
      for (int v = 0; v < 8; ++v) k[v * w + p] = values[v];
    }
  }
  return table;
}

}  // namespace animera
