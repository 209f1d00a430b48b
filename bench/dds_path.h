// SPDX-License-Identifier: MIT
//
// The latency benchmark's path out through DDS: a server of ours whose one destination is `destination
// dds` (the benchmark's target as its character), fed SourceFrames by a client::Sender, and a
// client::DdsReader in the benchmark taking the Pose samples. A round trip ends at the sample carrying
// the frame's sequence. Its stages come from the sample's server times: receive -> handed to the
// publisher's ring (the server stage, as the native path's), then ring -> DDS thread -> dds_write ->
// the reader (DDS out, network included).
#pragma once

#include <memory>
#include <span>
#include <thread>
#include <vector>

#include "base/latency_histogram.h"
#include "base/result.h"
#include "client/dds_reader.h"
#include "client/sender.h"
#include "latency_bench.h"
#include "math/quat.h"
#include "rig/skeleton.h"
#include "server/server.h"

namespace animera::bench {

class DdsPath {
 public:
  DdsPath() = default;
  DdsPath(const DdsPath&) = delete;
  DdsPath& operator=(const DdsPath&) = delete;
  ~DdsPath() { Stop(); }

  // Starts the server, the reader, and waits until DDS has matched them and a frame came through.
  Status Start(const Skeleton& source, const Skeleton& target);
  void Stop();

  // One frame there and back, counted in `report` unless it is null; false when no sample came within
  // the timeout.
  bool RoundTrip(std::span<const Quat> pose, LatencyReport* report);

 private:
  std::unique_ptr<server::Server> own_;
  std::thread thread_;
  std::unique_ptr<client::Sender> sender_;
  std::unique_ptr<client::DdsReader> reader_;
  std::vector<client::DdsPose> taken_;
};

}  // namespace animera::bench
