// SPDX-License-Identifier: MIT
//
// The server configuration file (server/config.h): any bytes through ParseServerConfig, as the file
// `server.conf` of an empty, read-only temporary directory, so every relative name it gives
// (`character NAME FILE`, `listen vmc ... skeleton FILE`, `map FILE`) resolves to nothing. Names that
// point elsewhere (absolute, with "..") are not refused but fail to open: the call runs under a
// FileGuard (file_guard.h), which also aborts on any attempt to write. Host names are never resolved
// (getaddrinfo below fails for every name). So a run reads no file, writes none and sends no packet; the
// directory is checked to stay empty as well.
#include <dirent.h>
#include <netdb.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fuzz/file_guard.h"
#include "server/config.h"

// Endpoint::Parse resolves a host name that is not a numeric address (destination, listen vmc). In the
// fuzzer that would be a DNS query per input: this replaces the C library's (and AddressSanitizer's
// interceptor, a weak symbol) with one that knows no names. Numeric addresses never reach it.
extern "C" int getaddrinfo(const char*, const char*, const struct addrinfo*, struct addrinfo** result) {
  if (result != nullptr) *result = nullptr;
  return EAI_NONAME;
}

namespace {

[[noreturn]] void Fail(const char* what) {
  std::fprintf(stderr, "server_config_fuzz: %s\n", what);
  std::abort();
}

struct EmptyDirectory {
  EmptyDirectory() {
    char name[] = "/tmp/animera_fuzz_config.XXXXXX";
    if (::mkdtemp(name) == nullptr) Fail("cannot make a temporary directory");
    path = name;
    ::chmod(name, 0500);  // nothing can be created in it
  }
  ~EmptyDirectory() { ::rmdir(path.c_str()); }
  bool empty() const {
    DIR* dir = ::opendir(path.c_str());
    if (dir == nullptr) return false;
    size_t entries = 0;
    while (const dirent* e = ::readdir(dir)) entries += std::string_view(e->d_name) != "." && std::string_view(e->d_name) != "..";
    ::closedir(dir);
    return entries == 0;
  }
  std::string path;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const EmptyDirectory directory;
  static const std::string path = directory.path + "/server.conf";
  static uint64_t runs = 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  {
    const animera::fuzz::FileGuard guard;
    (void)animera::server::ParseServerConfig(text, path);
  }
  if (++runs % 4096 == 0 && !directory.empty()) Fail("the parser created a file");
  return 0;
}
