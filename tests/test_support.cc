// SPDX-License-Identifier: MIT
#include "test_support.h"

#include <cstdio>
#include <filesystem>

namespace animera::test {

std::string TestData(const std::string& name) { return std::string(ANIMERA_TEST_DATA_DIR) + "/" + name; }

std::string ReadAndClose(std::FILE* file) {
  std::string text;
  std::fflush(file);
  std::rewind(file);
  char buffer[65536];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, file)) > 0;) text.append(buffer, n);
  std::fclose(file);
  return text;
}

std::string BuiltinCharacter(const std::string& name) { return std::string(ANIMERA_CHARACTERS_DIR) + "/" + name; }

std::string Capture(const std::string& name) {
  const std::string path = std::string(ANIMERA_CAPTURE_DIR) + "/" + name;
  if (!std::filesystem::exists(path)) {
    ADD_FAILURE() << path << " is missing: install Debian's assimp-testmodels (tools/setup.sh does)";
  }
  return path;
}

::testing::AssertionResult RotationNear(const glm::dquat& a, const glm::dquat& b, double radians) {
  const double angle = AngleBetween(a, b);
  if (angle <= radians) return ::testing::AssertionSuccess();
  char text[256];
  std::snprintf(text, sizeof text, "rotations differ by %.3g rad (limit %.3g): (%.7f %.7f %.7f %.7f) vs (%.7f %.7f %.7f %.7f) [x y z w]",
                angle, radians, a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w);
  return ::testing::AssertionFailure() << text;
}

::testing::AssertionResult RotationNear(const Quat& a, const Quat& b, double radians) {
  return RotationNear(ToGlmD(a), ToGlmD(b), radians);
}

}  // namespace animera::test
