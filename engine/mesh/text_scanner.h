// Tokenizer for the ASCII mesh formats that remembers line numbers, so that every parse
// error can say "file:line: what is wrong".
#pragma once

#include <cmath>
#include <concepts>
#include <cstdint>
#include <string>
#include <string_view>

#include "shapedb/status.h"

namespace shapedb::engine {

// Parses a whole token as a double (accepting a leading '+'); false if it is not a number.
[[nodiscard]] bool ParseDouble(std::string_view token, double* out);
// Parses a whole token as a signed 64-bit integer (accepting a leading '+').
[[nodiscard]] bool ParseInt(std::string_view token, std::int64_t* out);

class TextScanner {
 public:
  // `comment` starts a comment that runs to the end of the line ('\0' for none).
  TextScanner(std::string_view text, std::string_view source, char comment = '#')
      : text_(text), source_(source), comment_(comment) {}

  // The next whitespace-separated token, or an empty view at the end of the input. With
  // same_line, stops (returning empty) at the end of the current line instead.
  std::string_view Next(bool same_line = false);
  // Discards the rest of the current line, including its newline.
  void SkipLine();
  // True when only whitespace and comments remain.
  [[nodiscard]] bool AtEnd();
  // True when only whitespace and comments remain on the current line.
  [[nodiscard]] bool AtEndOfLine();
  // Bytes not yet consumed; used to refuse header counts the file cannot possibly hold.
  [[nodiscard]] std::size_t remaining() const { return text_.size() - pos_; }
  [[nodiscard]] std::size_t position() const { return pos_; }
  // Line (1-based) of the last token returned, or of the current position when there is none.
  [[nodiscard]] std::size_t line() const { return token_line_; }

  // InvalidArgument "source:line: what".
  [[nodiscard]] Status Error(std::string_view what) const;
  // InvalidArgument for input that ended too soon: "source:line: unexpected end of file: what".
  [[nodiscard]] Status Truncated(std::string_view what) const;

  // Reads a finite number; `describe()` names it in errors ("x of vertex 12") and is called
  // only when there is an error, so the common path builds no strings.
  template <std::invocable Describe>
  [[nodiscard]] Status ReadDouble(double* out, const Describe& describe, bool same_line = false) {
    const std::string_view tok = Next(same_line);
    if (tok.empty()) return Missing(describe(), same_line);
    if (!ParseDouble(tok, out)) return Error(describe() + " is not a number: " + Quote(tok));
    if (!std::isfinite(*out)) return Error(describe() + " is not finite: " + Quote(tok));
    return Status::OK();
  }
  // Reads an integer in [lo, hi].
  template <std::invocable Describe>
  [[nodiscard]] Status ReadInt(std::int64_t* out, std::int64_t lo, std::int64_t hi, const Describe& describe,
                               bool same_line = false) {
    const std::string_view tok = Next(same_line);
    if (tok.empty()) return Missing(describe(), same_line);
    if (!ParseInt(tok, out)) return Error(describe() + " is not an integer: " + Quote(tok));
    if (*out < lo || *out > hi) return OutOfRange(describe(), *out, lo, hi);
    return Status::OK();
  }
  [[nodiscard]] Status ReadDouble(double* out, std::string_view what, bool same_line = false) {
    return ReadDouble(
        out, [what] { return std::string(what); }, same_line);
  }
  [[nodiscard]] Status ReadInt(std::int64_t* out, std::int64_t lo, std::int64_t hi, std::string_view what,
                               bool same_line = false) {
    return ReadInt(
        out, lo, hi, [what] { return std::string(what); }, same_line);
  }

  // A token quoted for an error message, shortened and with control characters masked.
  [[nodiscard]] static std::string Quote(std::string_view token);

 private:
  void SkipSpaceAndComments(bool same_line);
  [[nodiscard]] Status Missing(const std::string& what, bool same_line) const;
  [[nodiscard]] Status OutOfRange(const std::string& what, std::int64_t v, std::int64_t lo, std::int64_t hi) const;

  std::string_view text_;
  std::string source_;
  char comment_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;        // line of pos_
  std::size_t token_line_ = 1;  // line of the last token
};

}  // namespace shapedb::engine
