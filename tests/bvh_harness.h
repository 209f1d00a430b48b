// SPDX-License-Identifier: MIT
//
// What the BVH tests (bvh*_test.cc) share: a small valid file that the bad-input tests each break in one
// place, and the parse errors they expect.
#pragma once

#include <string>
#include <string_view>

#include <gtest/gtest.h>

#include "io/bvh.h"

namespace animera::bvh_harness {

inline ::testing::AssertionResult Mentions(const std::string& message, const std::string& part) {
  if (message.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << message << "\" does not mention \"" << part << "\"";
}

inline std::string ErrorOf(std::string_view text, const std::string& where = "bad.bvh") {
  Result<BvhFile> parsed = ParseBvh(text, where);
  EXPECT_FALSE(parsed.ok()) << "parsed without error:\n" << text;
  return parsed.ok() ? std::string() : parsed.message();
}

inline std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// A small valid file; the bad-input tests each break one thing in it. Line numbers on the right.
inline const std::string kSmall =
    "HIERARCHY\n"                                                                  // 1
    "ROOT Hips\n"                                                                  // 2
    "{\n"                                                                          // 3
    "  OFFSET 0 0 0\n"                                                             // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"   // 5
    "  JOINT Spine\n"                                                              // 6
    "  {\n"                                                                        // 7
    "    OFFSET 0 10 0\n"                                                          // 8
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"                               // 9
    "    End Site\n"                                                               // 10
    "    {\n"                                                                      // 11
    "      OFFSET 0 5 0\n"                                                         // 12
    "    }\n"                                                                      // 13
    "  }\n"                                                                        // 14
    "}\n"                                                                          // 15
    "MOTION\n"                                                                     // 16
    "Frames: 2\n"                                                                  // 17
    "Frame Time: 0.5\n"                                                            // 18
    "1 2 3 10 20 30 40 50 60\n"                                                    // 19
    "4 5 6 11 21 31 41 51 61\n";                                                   // 20

}  // namespace animera::bvh_harness
