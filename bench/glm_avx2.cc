// SPDX-License-Identifier: MIT
//
// The GLM competitor compiled with -mavx2 -mfma, the AVX2 kernel backend's flags: the same loop as the
// baseline one in kernel_competitors.cc, vectorized as far as the compiler manages at this width. Only
// called after IsaSupported(Isa::kAvx2). GLM_FORCE_INLINE comes before every include so that no GLM
// function leaves this file compiled for AVX2; glm_view.h explains.
#define GLM_FORCE_INLINE

#include <cstddef>
#include <cstdint>

#include <glm/ext/quaternion_float.hpp>

#include "glm_view.h"

namespace animera::bench {

void RetargetGlmAvx2(const GlmView& view, const float* source, float* target) {
  const glm::quat* a = reinterpret_cast<const glm::quat*>(view.a);  // GLM stores x,y,z,w too
  const glm::quat* c = reinterpret_cast<const glm::quat*>(view.c);
  const glm::quat* in = reinterpret_cast<const glm::quat*>(source);
  glm::quat* out = reinterpret_cast<glm::quat*>(target);
  for (size_t j = 0; j < view.count; ++j) out[j] = a[j] * in[view.read[j]] * c[j];
}

}  // namespace animera::bench
