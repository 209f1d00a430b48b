// SPDX-License-Identifier: MIT
//
// For the tools' end-to-end tests (tools_e2e_*_test.cc): the servers and collectors they run, temporary
// paths, and a check that a message says what it should.
#pragma once

#include <unistd.h>

#include <chrono>
#include <string>

#include <gtest/gtest.h>

#include "loopback.h"
#include "test_support.h"
#include "tools_support.h"

namespace animera::tools::tools_e2e_harness {

using test::RunningServer;
using Datagram = test::CollectedDatagram;
using Collector = test::DatagramCollector;

inline ::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

using test::ReadAndClose;

inline std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "tools_e2e_" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace animera::tools::tools_e2e_harness
