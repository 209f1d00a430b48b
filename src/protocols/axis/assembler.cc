// SPDX-License-Identifier: MIT
#include "protocols/axis/assembler.h"

#include <algorithm>
#include <cstring>

#include "protocols/axis/binary_frame.h"
#include "protocols/axis/text_frame.h"

namespace animera::axis {
namespace {

bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

// A binary frame's first datagram: its header's tokens in place. A continuation that happens to begin
// with FF DD is taken as one only while it cannot be a header.
bool StartsHeader(std::span<const uint8_t> d) {
  return StartsBinary(d) && d.size() >= kHeaderBytes && d[62] == 0xFF && d[63] == 0xEE;
}

}  // namespace

void FrameAssembler::Add(std::span<const uint8_t> datagram, Consumer& consumer) {
  if (StartsHeader(datagram) || (StartsBinary(datagram) && waiting_ != Waiting::kBinary)) {
    Abandon(consumer);
    return StartBinary(datagram, consumer);
  }
  if (waiting_ == Waiting::kBinary) return ContinueBinary(datagram, consumer);
  if (!std::all_of(datagram.begin(), datagram.end(), IsTextByte)) {
    Abandon(consumer);
    return consumer.OnDrop(DropReason::kAxisNotAxis);
  }
  const std::string_view text(reinterpret_cast<const char*>(datagram.data()), datagram.size());
  if (waiting_ == Waiting::kText) {
    if (size_ + text.size() <= buffer_.size()) {
      std::memcpy(buffer_.data() + size_, text.data(), text.size());
      size_ += text.size();
      return Text(std::string_view(reinterpret_cast<const char*>(buffer_.data()), size_), true, false, consumer);
    }
    waiting_ = Waiting::kNothing, size_ = 0;
    consumer.OnDrop(DropReason::kAxisLength);  // the waiting frame; the datagram is read on its own
  }
  Text(text, false, true, consumer);
}

void FrameAssembler::StartBinary(std::span<const uint8_t> datagram, Consumer& consumer) {
  // The rest of the header is the decoder's to judge, once the frame is whole.
  if (!StartsHeader(datagram)) return consumer.OnDrop(DropReason::kAxisHeader);
  const size_t length = BinaryFrameLength(datagram);
  if (datagram.size() >= length) return consumer.OnBinaryFrame(datagram);  // a longer one is the decoder's kAxisLength
  if (length > buffer_.size()) return consumer.OnDrop(DropReason::kAxisLength);
  std::memcpy(buffer_.data(), datagram.data(), datagram.size());
  size_ = datagram.size();
  expected_ = length;
  waiting_ = Waiting::kBinary;
}

void FrameAssembler::ContinueBinary(std::span<const uint8_t> datagram, Consumer& consumer) {
  if (size_ + datagram.size() > expected_) {
    waiting_ = Waiting::kNothing, size_ = 0;
    return consumer.OnDrop(DropReason::kAxisLength);
  }
  std::memcpy(buffer_.data() + size_, datagram.data(), datagram.size());
  size_ += datagram.size();
  if (size_ < expected_) return;
  waiting_ = Waiting::kNothing, size_ = 0;  // before the call: the consumer reads the bytes, nothing more
  consumer.OnBinaryFrame(std::span<const uint8_t>(buffer_.data(), expected_));
}

void FrameAssembler::Text(std::string_view text, bool buffered, bool fresh, Consumer& consumer) {
  size_t at = 0;
  for (bool first = true;; first = false) {
    while (at < text.size() && IsSpace(text[at])) ++at;
    if (at == text.size()) break;
    if (!IsDigit(text[at])) {
      // Not the start of a frame: nothing more of the text can be read.
      waiting_ = Waiting::kNothing, size_ = 0;
      return consumer.OnDrop(fresh && first ? DropReason::kAxisNotAxis : DropReason::kAxisText);
    }
    const size_t end = text.find(kTerminator, at);
    if (end == std::string_view::npos) break;
    consumer.OnTextFrame(text.substr(at, end - at));
    at = end + kTerminator.size();
  }
  const std::string_view rest = text.substr(at);
  if (rest.empty()) {
    waiting_ = Waiting::kNothing, size_ = 0;
    return;
  }
  if (rest.size() > buffer_.size()) {
    waiting_ = Waiting::kNothing, size_ = 0;
    return consumer.OnDrop(DropReason::kAxisLength);
  }
  if (buffered) {
    std::memmove(buffer_.data(), rest.data(), rest.size());
  } else {
    std::memcpy(buffer_.data(), rest.data(), rest.size());
  }
  size_ = rest.size();
  waiting_ = Waiting::kText;
}

void FrameAssembler::Abandon(Consumer& consumer) {
  if (waiting_ == Waiting::kNothing) return;
  waiting_ = Waiting::kNothing, size_ = 0;
  consumer.OnDrop(DropReason::kAxisIncomplete);
}

}  // namespace animera::axis
