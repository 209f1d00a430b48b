// SPDX-License-Identifier: MIT
#include "tools/dds_listen.h"

#include <algorithm>
#include <cinttypes>
#include <vector>

#include "net/udp_socket.h"
#include "tools/listing_text.h"

namespace animera::tools {
namespace {

using listing::Printf;

constexpr uint64_t kWakeNs = 50'000'000;  // how often a quiet topic looks at the clock and the stop flag

std::string Since(uint64_t t, uint64_t capture) {
  if (t == 0) return "-";
  if (capture == 0) return Printf("%" PRIu64 " ns", t);
  return Printf("%+.1f us", static_cast<double>(static_cast<int64_t>(t - capture)) / 1e3);
}

void WriteLine(std::FILE* out, uint64_t sample, const client::DdsPose& p, uint64_t arrival) {
  const uint64_t c = p.capture_time_ns;
  std::fprintf(out,
               "sample %" PRIu64 ": '%s' on '%s' seq %" PRIu64 " session %s, generation %u, %zu joints, root joint %d; capture %s, "
               "pose %s, server receive %s, server send %s, arrival %s\n",
               sample, p.stream.c_str(), p.character.c_str(), p.sequence, listing::Hex(p.session).c_str(), p.generation,
               p.rotations.size(), p.root_joint, c ? Printf("%" PRIu64 " ns", c).c_str() : "-", Since(p.pose_time_ns, c).c_str(),
               Since(p.server_receive_time_ns, c).c_str(), Since(p.server_send_time_ns, c).c_str(), Since(arrival, c).c_str());
}

void WriteRows(std::FILE* out, uint64_t sample, const client::DdsPose& p, uint64_t arrival) {
  for (size_t j = 0; j < p.rotations.size(); ++j) {
    const Quat& q = p.rotations[j];
    const Vec3 r = static_cast<int>(j) == p.root_joint ? p.root_position : Vec3(0.0f);
    std::fprintf(out,
                 "%" PRIu64 ",%zu,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64
                 ",%" PRIu64 ",%s,%s,%" PRIu64 ",%u\n",
                 sample, j, q.x, q.y, q.z, q.w, r.x, r.y, r.z, p.sequence, p.capture_time_ns, p.pose_time_ns,
                 p.server_receive_time_ns, p.server_send_time_ns, arrival, p.stream.c_str(), p.character.c_str(), p.session,
                 p.generation);
  }
}

}  // namespace

std::string DdsListenReport::Format(const DdsListenOptions& options) const {
  return Printf("took %" PRIu64 " samples in %.3f s from topic '%s' (domain %u)", samples, static_cast<double>(duration_ns) / 1e9,
                options.reader.topic.c_str(), options.reader.domain);
}

Result<DdsListenReport> DdsListen(const DdsListenOptions& options, std::FILE* out, const std::atomic<bool>* stop) {
  Result<client::DdsReader> reader = client::DdsReader::Open(options.reader);
  if (!reader) return MakeError("dds-listen: topic '" + options.reader.topic + "': " + reader.message());
  if (options.csv) {
    std::fputs("sample,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,pose_time_ns,server_receive_time_ns,"
               "server_send_time_ns,arrival_ns,stream,character,session,generation\n",
               out);
  }
  DdsListenReport report;
  const uint64_t start = net::MonotonicNowNs();
  std::vector<client::DdsPose> poses;
  bool found = false;
  for (;;) {
    const uint64_t now = net::MonotonicNowNs();
    if (stop != nullptr && stop->load()) {
      report.stopped = true;
      break;
    }
    if (options.duration_ns > 0 && now - start >= options.duration_ns) break;
    const uint64_t wait = options.duration_ns > 0 ? std::min(kWakeNs, options.duration_ns - (now - start)) : kWakeNs;
    poses.clear();
    const size_t taken = reader->Take(poses, wait);
    if (!found && options.progress != nullptr) {
      if (const uint32_t writers = reader->Writers(); writers > 0) {
        std::fprintf(options.progress, "dds-listen: found %u writer(s) of topic '%s'\n", writers, options.reader.topic.c_str());
        std::fflush(options.progress);
        found = true;
      }
    }
    if (taken == 0) continue;
    const uint64_t arrival = net::MonotonicNowNs();
    for (const client::DdsPose& p : poses) {
      (options.csv ? WriteRows : WriteLine)(out, report.samples, p, arrival);
      if (++report.samples == options.max_samples) break;
    }
    std::fflush(out);
    if (report.samples == options.max_samples) break;
  }
  report.duration_ns = net::MonotonicNowNs() - start;
  return report;
}

}  // namespace animera::tools
