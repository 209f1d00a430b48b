// SPDX-License-Identifier: MIT
//
// `animera dds-listen`: joins a DDS domain, takes the Pose samples of one topic (protocol/pose.idl)
// through client::DdsReader and writes each as it comes, as a line for people or as CSV rows, until
// enough samples came, the time is up or the stop flag is set.
//
// Listing: one line per sample,
//   sample 2: '01_01' on 'humanik' seq 12 session 0x025e1d7d625fdeb8, generation 1, 22 joints, root joint 0;
//   capture 47804647521668 ns, pose +0.0 us, server receive +41.3 us, server send +46.0 us, arrival +828.7 us
// CSV columns: sample,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,pose_time_ns,
// server_receive_time_ns,server_send_time_ns,arrival_ns,stream,character,session,generation. One row per
// joint per sample in the sample's joint order; `sample` counts the samples written from 0, `joint` is
// the joint's index (a Pose carries no names), px,py,pz the root position on the root joint's row and
// 0,0,0 elsewhere. Times are as the sample carries them; arrival_ns is this host's CLOCK_MONOTONIC when
// the reader woke with the sample (one reading per batch taken). Floats have 9 significant digits, so
// they read back bit for bit.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>

#include "base/result.h"
#include "client/dds_reader.h"

namespace animera::tools {

struct DdsListenOptions {
  client::DdsReaderOptions reader;  // topic, domain, qos
  uint64_t max_samples = 0;         // > 0: stop after this many
  uint64_t duration_ns = 0;         // > 0: stop after this long
  bool csv = false;
  // If set, told when the first writer is found: a script starts its source after that line, so no
  // sample is sent before discovery has matched the two ends (best effort keeps none for later).
  std::FILE* progress = nullptr;
};

struct DdsListenReport {
  uint64_t samples = 0;
  uint64_t duration_ns = 0;
  bool stopped = false;  // by the stop flag
  // "took 600 samples in 5.012 s from topic 'stage_poses' (domain 0)"
  std::string Format(const DdsListenOptions& options) const;
};

// Fails only when the reader cannot be opened (a bad topic name, a domain Cyclone refuses).
Result<DdsListenReport> DdsListen(const DdsListenOptions& options, std::FILE* out, const std::atomic<bool>* stop = nullptr);

}  // namespace animera::tools
