// SPDX-License-Identifier: MIT
#include "fuzz/file_guard.h"

#include <dlfcn.h>
#include <fcntl.h>
#include <sys/stat.h>

#include <cctype>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace animera::fuzz {
namespace {

bool g_armed = false;
uint64_t g_refused = 0;

template <class F>
F Next(const char* name) {
  void* f = ::dlsym(RTLD_NEXT, name);
  if (f == nullptr) {
    std::fprintf(stderr, "file_guard: no %s after this program\n", name);
    std::abort();
  }
  return reinterpret_cast<F>(f);
}

[[noreturn]] void Written(const char* call, const char* path) {
  g_armed = false;  // so that libFuzzer can write the input that did this
  std::fprintf(stderr, "file_guard: the parser tried to open '%s' for writing (%s)\n", path ? path : "(null)", call);
  std::abort();
}

// libFuzzer's artifacts (crash-, leak-, timeout-, oom-, slow-unit-, after -artifact_prefix) end in '-' and
// the input's SHA-1 in hex. libFuzzer writes one from its crash, timeout and sanitizer death handlers,
// which run inside the parser's call when the parser crashes or hangs, with the guard still armed.
bool FuzzerArtifact(const char* path) {
  const size_t n = path != nullptr ? std::strlen(path) : 0;
  if (n < 41 || path[n - 41] != '-') return false;
  for (size_t i = n - 40; i < n; ++i) {
    if (!std::isxdigit(static_cast<unsigned char>(path[i]))) return false;
  }
  return true;
}

bool Writes(int flags) { return (flags & (O_WRONLY | O_RDWR | O_CREAT | O_TRUNC | O_APPEND)) != 0; }
bool Writes(const char* mode) { return mode != nullptr && std::strpbrk(mode, "wa+") != nullptr; }

// Refuses while armed: true when the call must fail with ENOENT.
template <class Mode>
bool Refuse(const char* call, const char* path, Mode mode) {
  if (!g_armed) return false;
  if (Writes(mode)) {
    if (FuzzerArtifact(path)) return false;
    Written(call, path);
  }
  ++g_refused;
  errno = ENOENT;
  return true;
}

mode_t ModeArgument(int flags, va_list args) {
  return (flags & O_CREAT) != 0 || (flags & O_TMPFILE) == O_TMPFILE ? static_cast<mode_t>(va_arg(args, int)) : 0;
}

}  // namespace

FileGuard::FileGuard() { g_armed = true; }
FileGuard::~FileGuard() { g_armed = false; }
uint64_t FileGuard::refused() { return g_refused; }

}  // namespace animera::fuzz

using animera::fuzz::Next;
using animera::fuzz::Refuse;

extern "C" {

FILE* fopen(const char* path, const char* mode) {
  if (Refuse("fopen", path, mode)) return nullptr;
  static const auto real = Next<FILE* (*)(const char*, const char*)>("fopen");
  return real(path, mode);
}

FILE* fopen64(const char* path, const char* mode) {
  if (Refuse("fopen64", path, mode)) return nullptr;
  static const auto real = Next<FILE* (*)(const char*, const char*)>("fopen64");
  return real(path, mode);
}

int open(const char* path, int flags, ...) {
  va_list args;
  va_start(args, flags);
  const mode_t mode = animera::fuzz::ModeArgument(flags, args);
  va_end(args);
  if (Refuse("open", path, flags)) return -1;
  static const auto real = Next<int (*)(const char*, int, ...)>("open");
  return real(path, flags, mode);
}

int open64(const char* path, int flags, ...) {
  va_list args;
  va_start(args, flags);
  const mode_t mode = animera::fuzz::ModeArgument(flags, args);
  va_end(args);
  if (Refuse("open64", path, flags)) return -1;
  static const auto real = Next<int (*)(const char*, int, ...)>("open64");
  return real(path, flags, mode);
}

int openat(int dir, const char* path, int flags, ...) {
  va_list args;
  va_start(args, flags);
  const mode_t mode = animera::fuzz::ModeArgument(flags, args);
  va_end(args);
  if (Refuse("openat", path, flags)) return -1;
  static const auto real = Next<int (*)(int, const char*, int, ...)>("openat");
  return real(dir, path, flags, mode);
}

int openat64(int dir, const char* path, int flags, ...) {
  va_list args;
  va_start(args, flags);
  const mode_t mode = animera::fuzz::ModeArgument(flags, args);
  va_end(args);
  if (Refuse("openat64", path, flags)) return -1;
  static const auto real = Next<int (*)(int, const char*, int, ...)>("openat64");
  return real(dir, path, flags, mode);
}

int creat(const char* path, mode_t mode) {
  if (Refuse("creat", path, O_CREAT | O_WRONLY | O_TRUNC)) return -1;
  static const auto real = Next<int (*)(const char*, mode_t)>("creat");
  return real(path, mode);
}

}  // extern "C"
