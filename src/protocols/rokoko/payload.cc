// SPDX-License-Identifier: MIT
#include "protocols/rokoko/payload.h"

#include <lz4frame.h>

#include <cstring>
#include <vector>

namespace animera::rokoko {

struct Payload::Lz4 {
  LZ4F_dctx* context = nullptr;
  ~Lz4() { LZ4F_freeDecompressionContext(context); }
};

namespace {

constexpr uint8_t kLz4Magic[4] = {0x04, 0x22, 0x4D, 0x18};  // 0x184D2204, little-endian

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// A one-byte frame in 4 MiB linked blocks: the block size and mode that need the most buffer space.
// Written with the streaming functions, as LZ4F_compressFrame would shrink the block size to the text's.
std::vector<uint8_t> LargestBlockFrame() {
  LZ4F_preferences_t preferences{};
  preferences.frameInfo.blockSizeID = LZ4F_max4MB;
  preferences.frameInfo.blockMode = LZ4F_blockLinked;
  const char text[] = "{";
  std::vector<uint8_t> frame(LZ4F_compressBound(1, &preferences) + LZ4F_HEADER_SIZE_MAX);
  LZ4F_cctx* context = nullptr;
  if (LZ4F_isError(LZ4F_createCompressionContext(&context, LZ4F_VERSION))) return {};
  size_t at = LZ4F_compressBegin(context, frame.data(), frame.size(), &preferences);
  if (!LZ4F_isError(at)) {
    const size_t body = LZ4F_compressUpdate(context, frame.data() + at, frame.size() - at, text, 1, nullptr);
    at = LZ4F_isError(body) ? body : at + body;
  }
  if (!LZ4F_isError(at)) {
    const size_t end = LZ4F_compressEnd(context, frame.data() + at, frame.size() - at, nullptr);
    at = LZ4F_isError(end) ? end : at + end;
  }
  LZ4F_freeCompressionContext(context);
  frame.resize(LZ4F_isError(at) ? 0 : at);
  return frame;
}

}  // namespace

Payload::Payload() : lz4_(std::make_unique<Lz4>()), buffer_(std::make_unique_for_overwrite<char[]>(kMaxText + kTextPadding)) {
  if (LZ4F_isError(LZ4F_createDecompressionContext(&lz4_->context, LZ4F_VERSION))) lz4_->context = nullptr;
  const std::vector<uint8_t> frame = LargestBlockFrame();
  PaddedText ignored;
  (void)Read(frame, ignored);
}

Payload::~Payload() = default;

bool Payload::IsLz4Frame(std::span<const uint8_t> d) { return d.size() >= 4 && std::memcmp(d.data(), kLz4Magic, 4) == 0; }

DropReason Payload::Read(std::span<const uint8_t> d, PaddedText& text) {
  char* out = buffer_.get();
  size_t size = 0;
  if (IsLz4Frame(d)) {
    if (lz4_->context == nullptr) return DropReason::kRokokoLz4;
    LZ4F_resetDecompressionContext(lz4_->context);
    // The whole frame in one call, straight into the buffer (stableDst: no copies of earlier blocks
    // into the context). A result other than 0 asks for more input: the frame is cut short, or its
    // text did not fit.
    LZ4F_decompressOptions_t options{};
    options.stableDst = 1;
    size_t produced = kMaxText, consumed = d.size();
    const size_t hint = LZ4F_decompress(lz4_->context, out, &produced, d.data(), &consumed, &options);
    if (LZ4F_isError(hint) || hint != 0 || consumed != d.size()) return DropReason::kRokokoLz4;
    size = produced;
  } else {
    if (d.size() > kMaxText) return DropReason::kRokokoNotRokoko;  // UDP never carries that much
    std::memcpy(out, d.data(), d.size());
    size = d.size();
  }
  // JSON v3 is an object: anything else is not a Rokoko frame.
  size_t first = 0;
  while (first < size && IsSpace(out[first])) ++first;
  if (first == size || out[first] != '{') return DropReason::kRokokoNotRokoko;
  std::memset(out + size, 0, kTextPadding);  // what the parser may read past the end is always the same
  text = PaddedText{out, size, kMaxText + kTextPadding};
  return DropReason::kNone;
}

}  // namespace animera::rokoko
