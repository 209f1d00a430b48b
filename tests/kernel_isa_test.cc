// SPDX-License-Identifier: MIT
//
// Every SIMD backend against the scalar reference, and the scalar reference against the formula
// evaluated in double, for joint counts that exercise block padding.
#include <array>
#include <random>

#include <gtest/gtest.h>

#include "kernel/isa.h"
#include "kernel/retarget_job.h"
#include "random_rig.h"
#include "kernel/retarget_table.h"
#include "test_support.h"

namespace animera {
namespace {

// Every count up to two AVX-512 blocks and one more (so every tail length of every ISA, with and
// without full blocks before it), then a few larger ones.
constexpr auto kJointCounts = [] {
  std::array<size_t, 34 + 3> counts{};
  for (size_t n = 0; n < 34; ++n) counts[n] = n;
  counts[34] = 63, counts[35] = 150, counts[36] = 257;
  return counts;
}();

struct Case {
  uint32_t source_count = 0;
  std::vector<JointPlan> plans;
  bool mirror = false;
};

// Random plans: mostly one source joint, some chains of 2-4, some constants.
Case RandomCase(std::mt19937& rng, size_t joints, bool with_chains, bool mirror) {
  Case c;
  c.source_count = static_cast<uint32_t>(joints + 5);
  c.mirror = mirror;
  std::uniform_int_distribution<uint32_t> source(0, c.source_count - 1);
  std::uniform_int_distribution<int> kind(0, 9);
  for (size_t j = 0; j < joints; ++j) {
    JointPlan plan;
    plan.a = FromGlm(test::RandomRotation(rng));
    plan.c = FromGlm(test::RandomRotation(rng));
    const int k = with_chains ? kind(rng) : 9;
    const int count = k == 0 ? 0 : k == 1 ? 2 + static_cast<int>(source(rng) % 3) : 1;
    for (int i = 0; i < count; ++i) plan.sources.push_back(source(rng));
    c.plans.push_back(std::move(plan));
  }
  return c;
}

constexpr uint32_t kMirrorSign[3] = {0, 0x80000000u, 0x80000000u};

std::vector<Quat> RunOn(Isa isa, const Case& c, std::span<const Quat> source) {
  const RetargetTable table = PackRetargetTable(isa, c.source_count, c.plans, c.mirror ? kMirrorSign : nullptr);
  // Guard words after the output catch any write past the last target joint.
  std::vector<Quat> target(c.plans.size() + 16, Quat{7, 7, 7, 7});  // a whole AVX-512 block of canaries
  RetargetJob job{&table, source, Vec3(0.0f), std::span<Quat>(target).first(c.plans.size()), nullptr};
  EXPECT_TRUE(job.Run());
  for (size_t i = c.plans.size(); i < target.size(); ++i) EXPECT_EQ(target[i], (Quat{7, 7, 7, 7})) << "wrote past the end";
  target.resize(c.plans.size());
  return target;
}

TEST(KernelIsa, ScalarReferenceEvaluatesThePlansFormula) {
  std::mt19937 rng(1);
  for (size_t n : kJointCounts) {
    for (bool mirror : {false, true}) {
      const Case c = RandomCase(rng, n, true, mirror);
      const std::vector<Quat> source = test::RandomPose(rng, c.source_count);
      const std::vector<Quat> got = RunOn(Isa::kScalar, c, source);
      for (size_t j = 0; j < n; ++j) {
        glm::dquat k(1, 0, 0, 0);
        for (uint32_t s : c.plans[j].sources) {
          glm::dquat q = ToGlmD(source[s]);
          if (mirror) q = glm::dquat(q.w, q.x, -q.y, -q.z);
          k = k * q;
        }
        const glm::dquat want = ToGlmD(c.plans[j].a) * k * ToGlmD(c.plans[j].c);
        ASSERT_TRUE(test::RotationNear(ToGlmD(got[j]), want, 1e-6)) << n << " joints, joint " << j;
      }
    }
  }
}

TEST(KernelIsa, EverySimdBackendEqualsScalarReference) {
  std::mt19937 rng(2);
  size_t backends = 0;
  for (Isa isa : SupportedIsas()) {
    if (isa == Isa::kScalar) continue;
    ++backends;
    for (size_t n : kJointCounts) {
      for (int variant = 0; variant < 4; ++variant) {
        const Case c = RandomCase(rng, n, variant & 1, variant & 2);
        const std::vector<Quat> source = test::RandomPose(rng, c.source_count);
        const std::vector<Quat> want = RunOn(Isa::kScalar, c, source);
        const std::vector<Quat> got = RunOn(isa, c, source);
        ASSERT_EQ(got.size(), n);
        for (size_t j = 0; j < n; ++j) {
          // FMA rounds once where the scalar reference rounds twice; nothing else may differ.
          ASSERT_NEAR(got[j].x, want[j].x, 1e-6f) << IsaName(isa) << " " << n << " joints, joint " << j;
          ASSERT_NEAR(got[j].y, want[j].y, 1e-6f) << IsaName(isa) << " " << n << " joints, joint " << j;
          ASSERT_NEAR(got[j].z, want[j].z, 1e-6f) << IsaName(isa) << " " << n << " joints, joint " << j;
          ASSERT_NEAR(got[j].w, want[j].w, 1e-6f) << IsaName(isa) << " " << n << " joints, joint " << j;
        }
      }
    }
  }
#if defined(ANIMERA_HAVE_X86_SIMD)
  // Silently comparing nothing would pass on any machine; say what was compared.
  RecordProperty("simd_backends_compared", static_cast<int>(backends));
  if (IsaSupported(Isa::kAvx2)) {
    EXPECT_GE(backends, 1u);
  }
#else
  EXPECT_EQ(backends, 0u) << "the scalar-reference build must not run SIMD backends";
#endif
}

TEST(KernelIsa, BestIsaIsSupportedAndWidest) {
  const Isa best = BestIsa();
  EXPECT_TRUE(IsaSupported(best));
  if (std::getenv("ANIMERA_ISA") == nullptr) {
    for (Isa isa : SupportedIsas()) EXPECT_LE(LaneWidth(isa), LaneWidth(best));
  }
#if defined(ANIMERA_SCALAR_REFERENCE)
  EXPECT_EQ(best, Isa::kScalar);
#endif
}

TEST(RetargetJob, RefusesWrongSizesOverlapAndMissingRig) {
  std::mt19937 rng(3);
  const Case c = RandomCase(rng, 10, false, false);
  const RetargetTable table = PackRetargetTable(Isa::kScalar, c.source_count, c.plans);
  std::vector<Quat> source(c.source_count), target(10), both(c.source_count + 10);
  EXPECT_TRUE((RetargetJob{&table, source, Vec3(0), target, nullptr}.Run()));
  EXPECT_FALSE((RetargetJob{nullptr, source, Vec3(0), target, nullptr}.Run()));
  EXPECT_FALSE((RetargetJob{&table, std::span<const Quat>(source).first(3), Vec3(0), target, nullptr}.Run()));
  EXPECT_FALSE((RetargetJob{&table, source, Vec3(0), std::span<Quat>(target).first(9), nullptr}.Run()));
  const std::span<Quat> all(both);
  EXPECT_FALSE((RetargetJob{&table, all.first(c.source_count), Vec3(0), all.subspan(c.source_count - 1, 10), nullptr}.Run()));
}

}  // namespace
}  // namespace animera
