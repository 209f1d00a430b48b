// SPDX-License-Identifier: MIT
//
// Paths to test data and assertions shared by the tests.
#pragma once

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "math/quat.h"

namespace animera::test {

// A file under tests/data.
std::string TestData(const std::string& name);
// A built-in character's file (src/io/characters): "humanik.skel", "ipi.bvh", "cmu.bvh".
std::string BuiltinCharacter(const std::string& name);
// A real capture from the assimp-testmodels package: "01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh".
// Fails the calling test (does not skip) when the package is missing: tools/setup.sh installs it.
std::string Capture(const std::string& name);

// Everything written to a temporary file (std::tmpfile), which it closes.
std::string ReadAndClose(std::FILE* file);

// Sign-agnostic rotation comparison: passes when the angle between a and b is within `radians`.
::testing::AssertionResult RotationNear(const glm::dquat& a, const glm::dquat& b, double radians);
::testing::AssertionResult RotationNear(const Quat& a, const Quat& b, double radians);

}  // namespace animera::test
