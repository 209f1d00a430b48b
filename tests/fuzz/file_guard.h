// SPDX-License-Identifier: MIT
//
// Keeps a fuzzed parser away from the file system. While a FileGuard is alive, every attempt of this
// process to open a file by name (fopen, fopen64, open, open64, openat, openat64, creat) fails with
// ENOENT, as if there were no such file, and an attempt to open one for writing aborts the run (a parser
// has no business writing), save for libFuzzer's own artifacts (a name ending in '-' and 40 hex
// digits), which it writes from its crash and timeout handlers while the parser's call is still under
// way. Parsers that read files named in their input (a configuration's character files, a .gltf's
// buffers) therefore read nothing, whatever the names: absolute, with "..", or percent-encoded, and none
// can block on a device or a pipe. Outside a guard the calls go to the C library as usual (libFuzzer
// reads and writes its corpus through them).
//
// The functions are replaced for the whole program by defining them here: the C library's are found
// after the program's own, and AddressSanitizer's own fopen interceptors are weak symbols.
#pragma once

#include <cstdint>

namespace animera::fuzz {

class FileGuard {
 public:
  FileGuard();
  ~FileGuard();
  FileGuard(const FileGuard&) = delete;
  FileGuard& operator=(const FileGuard&) = delete;

  static uint64_t refused();  // opens refused so far, by every guard
};

}  // namespace animera::fuzz
