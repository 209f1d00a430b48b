// SPDX-License-Identifier: MIT
#include "tools_support.h"

#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "test_support.h"

namespace animera::tools {

const BvhFile& Capture() {
  static const BvhFile capture = [] {
    Result<BvhFile> c = LoadBvh(test::Capture("01_01.bvh"));
    EXPECT_TRUE(c.ok()) << c.message();
    return std::move(*c);
  }();
  return capture;
}

DumpOutput RunDump(const std::string& path, bool csv) {
  DumpOutput d;
  std::FILE* out = std::tmpfile();
  std::FILE* problems = std::tmpfile();
  d.report = Dump(path, DumpOptions{csv}, out, problems);
  d.out = test::ReadAndClose(out);
  d.problems = test::ReadAndClose(problems);
  return d;
}

std::vector<CsvRow> ParseCsv(const std::string& text) {
  std::vector<CsvRow> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line,
            "frame,joint,qx,qy,qz,qw,px,py,pz,sequence,capture_time_ns,source_send_time_ns,server_receive_time_ns,"
            "server_send_time_ns,arrival_ns,stream,pose_time_ns,timecode");
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream fields(line);
    for (std::string s; std::getline(fields, s, ',');) f.push_back(s);
    if (f.size() == 17) f.emplace_back();  // no timecode: getline takes no empty field after the last comma
    EXPECT_EQ(f.size(), 18u) << line;
    if (f.size() != 18) continue;
    const auto u = [&](size_t i) { return std::strtoull(f[i].c_str(), nullptr, 10); };
    const auto x = [&](size_t i) { return std::strtof(f[i].c_str(), nullptr); };
    rows.push_back({u(0), f[1], Quat{x(2), x(3), x(4), x(5)}, Vec3(x(6), x(7), x(8)), u(9), u(10), u(11), u(12), u(13),
                    u(14), f[15], u(16), f[17]});
  }
  return rows;
}

}  // namespace animera::tools
