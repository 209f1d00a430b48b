// SPDX-License-Identifier: MIT
//
// For the tools' VMC tests (vmc_tools_*_test.cc): temporary paths, printf into a string, and a text's lines.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace animera::tools::vmc_tools_harness {

inline std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "vmc_tools_" + std::to_string(::getpid()) + "_" + name;
}

std::string Printf(const char* format, auto... values) {
  char text[512];
  std::snprintf(text, sizeof text, format, values...);
  return text;
}

inline std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

}  // namespace animera::tools::vmc_tools_harness
