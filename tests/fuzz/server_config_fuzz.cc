// SPDX-License-Identifier: MIT
//
// The server configuration file (server/config.h): any bytes through ParseServerConfig, as the file
// `server.conf` of an empty, read-only temporary directory, so every relative name it gives
// (`character NAME FILE`, `listen vmc ... skeleton FILE`, `map FILE`) resolves to nothing. Inputs that
// could name a file outside that directory (an absolute path, "..") are refused before the call, and
// host names are never resolved (getaddrinfo below fails for every name): a run reads no file and sends
// no packet. Nothing is written; the directory is checked to stay empty.
#include <dirent.h>
#include <netdb.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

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

// True when the text could name a file outside the directory: "..", or a '/' that begins a name (an
// absolute path) rather than separating two parts of one. Stricter than the parser's tokens on purpose.
bool MayLeave(std::string_view text) {
  if (text.find("..") != std::string_view::npos) return true;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '/') continue;
    if (i == 0) return true;
    const unsigned char before = static_cast<unsigned char>(text[i - 1]);
    const bool joins = (before >= 'a' && before <= 'z') || (before >= 'A' && before <= 'Z') || (before >= '0' && before <= '9') ||
                       before == '_' || before == '-' || before == '.';
    if (!joins) return true;
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const EmptyDirectory directory;
  static const std::string path = directory.path + "/server.conf";
  static uint64_t runs = 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (MayLeave(text)) return -1;
  (void)animera::server::ParseServerConfig(text, path);
  if (++runs % 4096 == 0 && !directory.empty()) Fail("the parser created a file");
  return 0;
}
