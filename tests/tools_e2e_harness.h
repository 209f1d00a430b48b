// SPDX-License-Identifier: MIT
//
// For the tools' end-to-end tests (tools_e2e_*_test.cc): the servers and collectors they run, temporary
// paths, and a check that a message says what it should.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "loopback.h"
#include "tools_support.h"

namespace animera::tools::tools_e2e_harness {

using test::RunningServer;
using Datagram = test::CollectedDatagram;
using Collector = test::DatagramCollector;

inline ::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

// What was written to a temporary file; closes it.
inline std::string ReadAndClose(std::FILE* file) {
  std::string text(static_cast<size_t>(std::ftell(file)), '\0');
  std::rewind(file);
  text.resize(std::fread(text.data(), 1, text.size(), file));
  std::fclose(file);
  return text;
}

inline std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "tools_e2e_" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace animera::tools::tools_e2e_harness
