// SPDX-License-Identifier: MIT
//
// The retarget kernels compared in benchmarks, all computing the same thing on the same rig:
//   naive   world-space 4x4 matrices: source forward kinematics, per joint a matrix inverse for the
//           world delta and another for the local rotation, as a straightforward implementation does;
//   glm     the per-joint sandwich A * q * C on glm::quat, array-of-structures, one joint at a time,
//           compiled once per ISA with the kernel backend's flags (glm_view.h) and run for the rig's;
//   kernel  ours: RetargetJob on the rig table, from the datagram's x,y,z,w layout;
//   memcpy  copying the source rotations to the target: the speed of light for moving the bytes.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>

#include "base/aligned_allocator.h"
#include "rig/retarget_builder.h"

namespace animera::bench {

// A source and a target skeleton of `joints` joints each, the same tree with different random joint
// axes and bone lengths, every target joint mapped to its source joint: every variant does the same
// per-joint work and none has chains to skip.
struct KernelBenchRig {
  Skeleton source, target;
  Retarget rig;
  AlignedVector<Quat> pose;  // one source frame, as it arrives on the wire

  // For naive: rest world matrices, rest local matrices, parents.
  std::vector<glm::mat4> source_rest_world, target_rest_world, target_rest_local;
  std::vector<int> source_parent, target_parent, source_of_target;
  std::vector<glm::vec3> source_offset;
  // For glm: A and C per target joint and the source index read.
  std::vector<glm::quat> a, c;
  std::vector<uint32_t> read;
};

// The rig table is laid out for `isa`, and RetargetKernel and RetargetGlm run that ISA's code.
KernelBenchRig MakeKernelBenchRig(size_t joints, Isa isa, uint32_t seed = 1);

// Scratch the naive variant needs (world matrices), allocated once outside the timed loop.
struct NaiveScratch {
  std::vector<glm::mat4> source_world, target_world;
};

void RetargetNaive(const KernelBenchRig& r, std::span<const Quat> source, std::span<Quat> target, NaiveScratch& s);
void RetargetGlm(const KernelBenchRig& r, std::span<const Quat> source, std::span<Quat> target);
void RetargetKernel(const KernelBenchRig& r, std::span<const Quat> source, std::span<Quat> target);
void CopyMemcpy(std::span<const Quat> source, std::span<Quat> target);

// The arithmetic floor for `isa`: the kernel's 32 multiply/FMA operations per joint (two Hamilton
// products) at this core's measured peak rate of such operations at the ISA's width. Measured, not
// assumed: one Run() is kRounds rounds of 12 independent FMA chains, timed like any other variant.
struct FmaProbe {
  static constexpr uint64_t kRounds = 256;
  float (*chains)(uint64_t rounds) = nullptr;
  double lanes = 4;
  float Run() const { return chains(kRounds); }
  // ns per joint at peak, from the measured ns of one Run().
  double NsPerJoint(double ns_per_run) const;
};
FmaProbe FmaProbeFor(Isa isa);
inline constexpr int kFmaOpsPerJoint = 32;

}  // namespace animera::bench
