// SPDX-License-Identifier: MIT
#include "tools_support.h"

#include <cstdio>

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
  for (auto [file, text] : {std::pair{out, &d.out}, std::pair{problems, &d.problems}}) {
    std::fflush(file);
    std::rewind(file);
    char buffer[65536];
    size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, file)) > 0) text->append(buffer, n);
    std::fclose(file);
  }
  return d;
}

}  // namespace animera::tools
