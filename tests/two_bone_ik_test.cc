// SPDX-License-Identifier: MIT
//
// The analytic two-bone IK against a slow numerical one that shares no code with it: the foot's
// distance to the goal minimised over the two joint angles (thigh and shin in the plane through the
// hip, the goal and the FK knee, knee on the FK knee's side), by a grid and then a pattern search in
// double precision.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "contacts/two_bone_ik.h"

namespace animera::contacts {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Oracle {
  glm::dvec3 knee, ankle;
  double distance;  // the least foot distance to the goal it found
};

Oracle NumericalIk(glm::dvec3 hip, glm::dvec3 fk_knee, glm::dvec3 goal, double upper, double lower) {
  const glm::dvec3 e0 = glm::normalize(goal - hip);
  const glm::dvec3 pole = fk_knee - hip;
  const glm::dvec3 e1 = glm::normalize(pole - e0 * glm::dot(e0, pole));
  const auto knee_at = [&](double a) { return hip + upper * (std::cos(a) * e0 + std::sin(a) * e1); };
  const auto ankle_at = [&](double a, double b) { return knee_at(a) + lower * (std::cos(b) * e0 + std::sin(b) * e1); };
  const auto cost = [&](double a, double b) { return glm::length(ankle_at(a, b) - goal); };
  // The thigh angle in (0, pi): the knee on the pole's side of the hip-goal line.
  double best_a = 0, best_b = 0, best = 1e300;
  for (int i = 1; i < 180; ++i) {
    for (int k = -180; k < 180; ++k) {
      const double a = i * kPi / 180, b = k * kPi / 180;
      if (const double c = cost(a, b); c < best) best = c, best_a = a, best_b = b;
    }
  }
  for (double step = kPi / 180; step > 1e-12; step *= 0.5) {
    for (bool moved = true; moved;) {
      moved = false;
      for (const auto& [da, db] : {std::pair{step, 0.0}, {-step, 0.0}, {0.0, step}, {0.0, -step}}) {
        const double a = std::clamp(best_a + da, 1e-9, kPi - 1e-9);
        if (const double c = cost(a, best_b + db); c < best) best = c, best_a = a, best_b += db, moved = true;
      }
    }
  }
  return {knee_at(best_a), ankle_at(best_a, best_b), best};
}

glm::quat RandomRotation(std::mt19937& rng) {
  std::normal_distribution<float> n;
  return glm::normalize(glm::quat(n(rng), n(rng), n(rng), n(rng)));
}

// A leg with random bone lengths, frames and an FK knee bent by a random amount.
struct RandomLeg {
  LegChain chain;
  glm::vec3 upper_bone, lower_bone;  // in the upper and lower joints' own frames
  float full = 0;
};
RandomLeg MakeLeg(std::mt19937& rng) {
  std::uniform_real_distribution<float> length(0.2f, 1.0f), bend(0.05f, 2.5f), unit(-1, 1);
  RandomLeg leg;
  leg.chain.upper_world = RandomRotation(rng);
  leg.chain.lower_world = RandomRotation(rng);
  leg.chain.hip = glm::vec3(unit(rng), unit(rng), unit(rng));
  const glm::vec3 thigh = leg.chain.upper_world * glm::vec3(0, -1, 0) * length(rng);
  // The shin bent from the thigh's direction by `bend` about an axis across it.
  const glm::vec3 across = glm::normalize(glm::cross(thigh, glm::vec3(unit(rng), unit(rng), unit(rng))));
  const glm::vec3 shin = glm::angleAxis(bend(rng), across) * glm::normalize(thigh) * length(rng);
  leg.chain.knee = leg.chain.hip + thigh;
  leg.chain.ankle = leg.chain.knee + shin;
  leg.upper_bone = glm::conjugate(leg.chain.upper_world) * thigh;
  leg.lower_bone = glm::conjugate(leg.chain.lower_world) * shin;
  leg.full = glm::length(thigh) + glm::length(shin);
  return leg;
}

// Where the solution's rotations put the knee and ankle, by forward kinematics.
std::pair<glm::vec3, glm::vec3> Fk(const RandomLeg& leg, const LegSolution& s) {
  const glm::vec3 knee = leg.chain.hip + s.upper_world * leg.upper_bone;
  return {knee, knee + s.lower_world * leg.lower_bone};
}

TEST(TwoBoneIk, AgreesWithTheNumericalOracleWhereReachable) {
  std::mt19937 rng(22);
  constexpr float kSoft = 0.02f;
  size_t cases = 0, near_folded = 0, near_full = 0;
  for (int i = 0; i < 300; ++i) {
    const RandomLeg leg = MakeLeg(rng);
    const float upper = glm::length(leg.chain.knee - leg.chain.hip), lower = glm::length(leg.chain.ankle - leg.chain.knee);
    const float shortest = std::abs(upper - lower) + 0.01f * leg.full, longest = (1 - kSoft) * leg.full;
    std::uniform_real_distribution<float> reach(shortest, longest), unit(-1, 1);
    const glm::vec3 direction = glm::normalize(glm::vec3(unit(rng), unit(rng), unit(rng)));
    const float d = reach(rng);
    const glm::vec3 goal = leg.chain.hip + direction * d;
    const LegSolution solved = SolveTwoBoneIk(leg.chain, goal, kSoft);
    const auto [knee, ankle] = Fk(leg, solved);
    const Oracle oracle = NumericalIk(leg.chain.hip, leg.chain.knee, goal, upper, lower);
    const double tolerance = 1e-4 * leg.full;
    ASSERT_LT(oracle.distance, 1e-6 * leg.full) << "case " << i;  // reachable: the oracle reaches it
    EXPECT_LT(glm::length(glm::dvec3(ankle) - oracle.ankle), tolerance) << "case " << i;
    EXPECT_LT(glm::length(glm::dvec3(knee) - oracle.knee), tolerance) << "case " << i;
    EXPECT_LT(glm::length(ankle - goal), tolerance) << "case " << i;
    EXPECT_LT(glm::length(solved.ankle - ankle), tolerance) << "case " << i;  // what it reports is what FK gives
    ++cases;
    near_folded += d < shortest + 0.1f * (longest - shortest);
    near_full += d > longest - 0.1f * (longest - shortest);
  }
  EXPECT_EQ(cases, 300u);
  // The random goals reach both ends of the reachable range.
  EXPECT_GT(near_folded, 10u);
  EXPECT_GT(near_full, 10u);
}

TEST(TwoBoneIk, ClampsUnreachableGoalsSmoothlyShortOfFullExtension) {
  std::mt19937 rng(7);
  constexpr float kSoft = 0.02f;
  for (int i = 0; i < 100; ++i) {
    const RandomLeg leg = MakeLeg(rng);
    // Just beyond reach, where the clamp is still visibly short of full extension (far beyond, it
    // comes within float's precision of it).
    std::uniform_real_distribution<float> unit(-1, 1), beyond(1.0f, 1.04f);
    const glm::vec3 direction = glm::normalize(glm::vec3(unit(rng), unit(rng), unit(rng)));
    const float d = leg.full * beyond(rng);
    const glm::vec3 goal = leg.chain.hip + direction * d;
    const LegSolution solved = SolveTwoBoneIk(leg.chain, goal, kSoft);
    const auto [knee, ankle] = Fk(leg, solved);
    const glm::vec3 reach = ankle - leg.chain.hip;
    // Towards the goal, short of full extension but within the soft band.
    EXPECT_GT(glm::dot(glm::normalize(reach), direction), 1 - 1e-5f) << "case " << i;
    EXPECT_LT(glm::length(reach), leg.full) << "case " << i;
    EXPECT_GT(glm::length(reach), (1 - kSoft) * leg.full) << "case " << i;
    // As close as a leg can be, give or take the soft band: the oracle's straight leg.
    const float upper = glm::length(leg.chain.knee - leg.chain.hip), lower = glm::length(leg.chain.ankle - leg.chain.knee);
    const Oracle oracle = NumericalIk(leg.chain.hip, leg.chain.knee, goal, upper, lower);
    EXPECT_NEAR(oracle.distance, d - leg.full, 1e-4 * leg.full);
    EXPECT_LT(glm::length(ankle - goal) - oracle.distance, kSoft * leg.full + 1e-4f * leg.full);
  }
}

TEST(TwoBoneIk, SoftReachIsContinuousAndMonotone) {
  constexpr float kFull = 1.0f, kSoft = 0.05f;
  float previous = SoftReach(0.5f, kFull, kSoft);
  for (float d = 0.5f; d < 1.15f; d += 1e-4f) {
    const float r = SoftReach(d, kFull, kSoft);
    EXPECT_GE(r, previous);
    EXPECT_LT(r - previous, 1.01e-4f);  // slope at most 1: no jump where the clamp begins
    EXPECT_LT(r, kFull);
    if (d <= (1 - kSoft) * kFull) {
      EXPECT_EQ(r, d);
    }
    previous = r;
  }
  EXPECT_LE(SoftReach(100.0f, kFull, kSoft), kFull);
  EXPECT_EQ(SoftReach(2.0f, kFull, 0.0f), kFull);  // no band: a hard clamp
}

TEST(TwoBoneIk, AStraightLegBendsItsKneeTowardsTheBendDirection) {
  LegChain leg;
  leg.hip = glm::vec3(0, 1, 0);
  leg.knee = glm::vec3(0, 0.5f, 0);
  leg.ankle = glm::vec3(0, 0, 0);
  leg.bend = glm::vec3(0, 0, 1);
  const LegSolution solved = SolveTwoBoneIk(leg, glm::vec3(0, 0.2f, 0), 0.02f);
  EXPECT_GT(solved.knee.z, 0.1f);
  EXPECT_NEAR(glm::length(solved.ankle - glm::vec3(0, 0.2f, 0)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(solved.knee - leg.hip), 0.5f, 1e-5f);
}

}  // namespace
}  // namespace animera::contacts
