// SPDX-License-Identifier: MIT
//
// Reads a text file as lines of whitespace-separated tokens, tracking line numbers for error messages.
// Accepts spaces or tabs, LF or CRLF line ends, and an optional UTF-8 byte order mark.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "base/result.h"

namespace animera {

// Reads a whole file into memory. The error names the path and the system's reason.
Result<std::string> ReadFile(const std::string& path);
// Writes a whole file, replacing it only once everything is written (write to PATH.tmp, then rename),
// so an existing file is never left half overwritten.
Status WriteFile(const std::string& path, std::string_view contents);

class TextReader {
 public:
  // `where` names the source in messages (usually the path); `comment` starts a comment to end of line
  // ('\0' for none).
  TextReader(std::string_view text, std::string where, char comment = '#');

  // Advances to the next line with at least one token. Returns false at the end of the text.
  bool NextLine();
  const std::vector<std::string_view>& tokens() const { return tokens_; }
  size_t line_number() const { return line_number_; }
  std::string_view line() const { return line_; }
  // "where:line: " for messages about the current line.
  std::string Here() const;
  const std::string& where() const { return where_; }
  Error Fail(const std::string& message) const { return MakeError(Here() + message); }

 private:
  std::string_view text_;
  std::string where_;
  char comment_;
  size_t position_ = 0;
  size_t line_number_ = 0;
  std::string_view line_;
  std::vector<std::string_view> tokens_;
};

// How Quoted shows text. The default suits a line of a text file in a message.
struct QuoteStyle {
  char quote = '\'';
  size_t most = 100;  // bytes of the text shown; longer text ends in "..." inside the quotes
  bool trim = true;   // leading and trailing spaces, tabs and '\r' dropped
  // For bytes that may be anything (a file's first bytes, a string off the wire): the quote and '\'
  // after a '\'; newline, carriage return and tab as \n, \r, \t; other control characters, and
  // bytes that are not part of valid UTF-8, as \xNN. Valid UTF-8 is shown as it is.
  bool escape = false;
};

// Text quoted for a message, cut to `style.most` bytes, so a line of random bytes cannot make a
// megabyte message.
std::string Quoted(std::string_view text, const QuoteStyle& style = {});

// A name read from a file (a joint's, a node's, a clip's, a skeleton's) as every message shows it: in
// single quotes, at most kShownNameBytes bytes of it and never part of a character, longer names ending
// in "..." inside the quotes, control characters and invalid UTF-8 escaped as Quoted's `escape` does.
inline constexpr size_t kShownNameBytes = 64;
std::string QuotedName(std::string_view name);

// Parses a whole token as a finite number; false for anything else (including "1.5x", "nan", "inf").
bool ParseFloat(std::string_view token, float& value);
bool ParseDouble(std::string_view token, double& value);
bool ParseInt(std::string_view token, long long& value);

}  // namespace animera
