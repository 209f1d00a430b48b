// SPDX-License-Identifier: MIT
#include "base/text_reader.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace animera {

Result<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) return MakeError(path + ": read failed: " + std::strerror(errno));
  return contents.str();
}

Status WriteFile(const std::string& path, std::string_view contents) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return MakeError(path + ": cannot create: " + std::strerror(errno));
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      const std::string reason = std::strerror(errno);
      std::remove(temporary.c_str());
      return MakeError(path + ": write failed: " + reason);
    }
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(temporary.c_str());
    return MakeError(path + ": cannot replace: " + reason);
  }
  return Ok{};
}

TextReader::TextReader(std::string_view text, std::string where, char comment)
    : text_(text), where_(std::move(where)), comment_(comment) {
  if (text_.substr(0, 3) == "\xEF\xBB\xBF") position_ = 3;
}

bool TextReader::NextLine() {
  while (position_ < text_.size()) {
    const size_t end = std::min(text_.find('\n', position_), text_.size());
    line_ = text_.substr(position_, end - position_);
    position_ = end + 1;
    ++line_number_;
    std::string_view content = line_;
    if (comment_ != '\0') content = content.substr(0, content.find(comment_));
    tokens_.clear();
    size_t i = 0;
    while (i < content.size()) {
      while (i < content.size() && (content[i] == ' ' || content[i] == '\t' || content[i] == '\r')) ++i;
      const size_t start = i;
      while (i < content.size() && content[i] != ' ' && content[i] != '\t' && content[i] != '\r') ++i;
      if (i > start) tokens_.push_back(content.substr(start, i - start));
    }
    if (!tokens_.empty()) return true;
  }
  tokens_.clear();
  return false;
}

std::string TextReader::Here() const { return where_ + ":" + std::to_string(line_number_) + ": "; }

namespace {

template <class T>
bool ParseNumber(std::string_view token, T& value) {
  // from_chars takes no '+'; strip one, but never let "+-1" through as -1.
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && token.front() == '-') return false;
  }
  if (token.empty()) return false;
  T parsed{};
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), parsed);
  if (end != token.data() + token.size()) return false;
  if constexpr (std::is_floating_point_v<T>) {
    // from_chars reports underflow ("1e-50" as a float) as out of range too; that text is a valid
    // number whose nearest value is 0 or a denormal, so only overflow is rejected.
    if (ec == std::errc::result_out_of_range) {
      const std::string copy(token);
      const double nearest = std::strtod(copy.c_str(), nullptr);
      if (!(std::abs(nearest) <= static_cast<double>(std::numeric_limits<T>::min()))) return false;
      parsed = static_cast<T>(nearest);
    } else if (ec != std::errc()) {
      return false;
    }
    if (!std::isfinite(parsed)) return false;
  } else {
    if (ec != std::errc()) return false;
  }
  value = parsed;
  return true;
}

// The length of the valid UTF-8 sequence `text` begins with, or 0 when it begins with none (or with
// ASCII).
size_t Utf8SequenceLength(std::string_view text) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(text[i]); };
  const unsigned char lead = byte(0);
  size_t length = 0;
  unsigned char low = 0x80, high = 0xBF;  // the second byte's range: narrower after E0, ED, F0, F4
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
    if (lead == 0xE0) low = 0xA0;   // overlong
    if (lead == 0xED) high = 0x9F;  // surrogates
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
    if (lead == 0xF0) low = 0x90;   // overlong
    if (lead == 0xF4) high = 0x8F;  // past U+10FFFF
  } else {
    return 0;
  }
  if (text.size() < length || byte(1) < low || byte(1) > high) return 0;
  for (size_t i = 2; i < length; ++i) {
    if (byte(i) < 0x80 || byte(i) > 0xBF) return 0;
  }
  return length;
}

void AppendEscaped(std::string& out, std::string_view text, char quote) {
  for (size_t i = 0; i < text.size();) {
    const char c = text[i];
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x80) {
      const size_t length = Utf8SequenceLength(text.substr(i));
      if (length > 0) {
        out.append(text.substr(i, length));
        i += length;
        continue;
      }
    }
    ++i;
    if (c == quote || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (c == '\n' || c == '\r' || c == '\t') {
      out.push_back('\\');
      out.push_back(c == '\n' ? 'n' : c == '\r' ? 'r' : 't');
    } else if (u < 0x20 || u >= 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", u);
      out.append(hex);
    } else {
      out.push_back(c);
    }
  }
}

}  // namespace

// Appends rather than "'" + text + "'", which trips GCC 12's false -Wrestrict warning.
std::string Quoted(std::string_view text, const QuoteStyle& style) {
  if (style.trim) {
    const size_t first = text.find_first_not_of(" \t\r");
    text = first == std::string_view::npos ? std::string_view() : text.substr(first);
    text = text.substr(0, text.find_last_not_of(" \t\r") + 1);
  }
  const std::string_view shown = text.substr(0, style.most);
  std::string quoted(1, style.quote);
  if (style.escape) {
    AppendEscaped(quoted, shown, style.quote);
  } else {
    quoted.append(shown);
  }
  if (text.size() > shown.size()) quoted.append("...");
  quoted.push_back(style.quote);
  return quoted;
}

std::string QuotedName(std::string_view name) {
  size_t shown = std::min(name.size(), kShownNameBytes);
  // Back to the start of a character: a UTF-8 continuation byte is 10xxxxxx.
  while (shown < name.size() && shown > 0 && (static_cast<unsigned char>(name[shown]) & 0xC0) == 0x80) --shown;
  std::string quoted(1, '\'');
  AppendEscaped(quoted, name.substr(0, shown), '\'');
  if (shown < name.size()) quoted.append("...");
  quoted.push_back('\'');
  return quoted;
}

bool ParseFloat(std::string_view token, float& value) { return ParseNumber(token, value); }
bool ParseDouble(std::string_view token, double& value) { return ParseNumber(token, value); }
bool ParseInt(std::string_view token, long long& value) { return ParseNumber(token, value); }

}  // namespace animera
