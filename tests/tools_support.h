// SPDX-License-Identifier: MIT
//
// What the tools' tests share: the capture they stream, a recorder running in a thread, and dump's
// output as strings.
#pragma once

#include <atomic>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "io/bvh.h"
#include "tools/dump.h"
#include "tools/recorder.h"

namespace animera::tools {

// A recorder running in a thread until Finish().
class RunningRecorder {
 public:
  explicit RunningRecorder(RecordOptions options) {
    Result<Recorder> r = Recorder::Open(std::move(options));
    EXPECT_TRUE(r.ok()) << r.message();
    recorder_.emplace(std::move(*r));
    thread_ = std::thread([this] { report_ = recorder_->Run(&stop_); });
  }
  ~RunningRecorder() { Finish(); }
  net::Endpoint endpoint() const { return recorder_->local_endpoint(); }
  const RecordReport& Finish() {
    if (thread_.joinable()) {
      stop_ = true;
      thread_.join();
    }
    return report_;
  }

 private:
  std::optional<Recorder> recorder_;
  std::atomic<bool> stop_{false};
  RecordReport report_;
  std::thread thread_;
};

// CMU 01_01 from Debian's assimp-testmodels, loaded once: the capture the tools' tests stream.
const BvhFile& Capture();

// Dump's output (and its problem lines) as strings.
struct DumpOutput {
  Result<DumpReport> report = MakeError("not run");
  std::string out, problems;
};
DumpOutput RunDump(const std::string& path, bool csv);

// One row of `dump --csv`: a joint of a recorded TargetFrame.
struct CsvRow {
  uint64_t frame;
  std::string joint;
  Quat q;
  Vec3 p;
  uint64_t sequence, capture, source_send, server_receive, server_send, arrival;
  std::string stream;
  uint64_t pose_time;
  std::string timecode;  // empty: the frame carries none
};
// Every row, after checking the header line.
std::vector<CsvRow> ParseCsv(const std::string& text);

}  // namespace animera::tools
