// SPDX-License-Identifier: MIT
//
// For the VMC tests (vmc_*_test.cc): characters by name, VMC bundles built by hand, and the angle between
// two directions with its printed form.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "io/formats.h"
#include "protocols/osc/osc.h"

namespace animera::vmc_harness {

inline CharacterFile Load(const std::string& name) { return std::move(LoadCharacter(name).value()); }

// A datagram of one bundle built by hand: each message (address, bone name, 7 floats) or a bare address.
struct Message {
  std::string address, name;
  std::vector<float> values;
};
inline std::vector<uint8_t> Bundle(const std::vector<Message>& messages) {
  std::vector<uint8_t> buffer(8192);
  osc::Writer w(buffer);
  w.BeginBundle();
  for (const Message& m : messages) {
    const std::string tags = (m.name.empty() ? "" : "s") + std::string(m.values.size(), 'f');
    w.BeginMessage(m.address, tags);
    if (!m.name.empty()) w.AddString(m.name);
    for (float v : m.values) w.AddFloat(v);
    w.EndMessage();
  }
  w.EndBundle();
  EXPECT_FALSE(w.overflowed());
  return {w.bytes().begin(), w.bytes().end()};
}
inline Message BonePos(const std::string& name, Vec3 p, Quat q = kIdentityQuat) {
  return {"/VMC/Ext/Bone/Pos", name, {p.x, p.y, p.z, q.x, q.y, q.z, q.w}};
}
inline const Message kApply{"/VMC/Ext/Blend/Apply", "", {}};

inline std::string Sci(double x) {
  char s[32];
  std::snprintf(s, sizeof s, "%.3g", x);
  return s;
}

inline double Angle(glm::dvec3 a, glm::dvec3 b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

}  // namespace animera::vmc_harness
