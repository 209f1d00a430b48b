// SPDX-License-Identifier: MIT
#include "protocols/axis/text_frame.h"

#include <charconv>

namespace animera::axis {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

// The next white-space-separated token of `text` from `at`; empty at the end.
std::string_view NextToken(std::string_view text, size_t& at) {
  while (at < text.size() && IsSpace(text[at])) ++at;
  const size_t start = at;
  while (at < text.size() && !IsSpace(text[at])) ++at;
  return text.substr(start, at - start);
}

}  // namespace

bool IsTextByte(unsigned char c) { return (c >= 0x20 && c != 0x7F) || c == '\t' || c == '\r' || c == '\n'; }

DropReason ReadTextFrame(std::string_view text, size_t bones, std::span<float> values, Frame& frame) {
  size_t at = 0;
  const std::string_view index = NextToken(text, at);
  uint32_t avatar = 0;
  const auto parsed = std::from_chars(index.data(), index.data() + index.size(), avatar);
  if (index.empty() || parsed.ec != std::errc() || parsed.ptr != index.data() + index.size()) return DropReason::kAxisText;
  const std::string_view name = NextToken(text, at);
  if (name.empty() || name.size() > kMaxNameBytes) return DropReason::kAxisText;
  size_t count = 0;
  for (std::string_view token = NextToken(text, at); !token.empty(); token = NextToken(text, at)) {
    if (count == values.size()) return DropReason::kJointCountMismatch;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), values[count]);
    if (ec == std::errc::result_out_of_range) return DropReason::kNonFinite;
    if (ec != std::errc() || end != token.data() + token.size()) return DropReason::kAxisText;
    ++count;
  }
  if (!LayoutOfCount(bones, count, frame.layout)) return DropReason::kJointCountMismatch;
  frame.form = Form::kText;
  frame.avatar_index = avatar;
  frame.name = name;
  frame.numbered = false;
  frame.frame_index = 0;
  frame.values = values.first(count);
  return DropReason::kNone;
}

}  // namespace animera::axis
