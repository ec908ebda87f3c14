#include "engine/mesh/text_scanner.h"

#include <charconv>
#include <cmath>

namespace shapedb::engine {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

}  // namespace

std::string TextScanner::Quote(std::string_view token) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (char c : token.substr(0, kMax)) out += (static_cast<unsigned char>(c) < 32 || c == 127) ? '?' : c;
  if (token.size() > kMax) out += "...";
  return out + "'";
}

bool ParseDouble(std::string_view token, double* out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), *out);
  if (ec == std::errc::result_out_of_range) {
    // from_chars leaves *out alone on overflow: report it as infinite so the caller refuses it.
    *out = HUGE_VAL;
    return ptr == token.data() + token.size();
  }
  return ec == std::errc() && ptr == token.data() + token.size();
}

bool ParseInt(std::string_view token, std::int64_t* out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return ec == std::errc() && ptr == token.data() + token.size();
}

void TextScanner::SkipSpaceAndComments(bool same_line) {
  while (pos_ < text_.size()) {
    const char c = text_[pos_];
    if (c == '\n') {
      if (same_line) return;
      ++line_;
      ++pos_;
    } else if (IsSpace(c)) {
      ++pos_;
    } else if (comment_ != '\0' && c == comment_) {
      while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    } else {
      return;
    }
  }
}

std::string_view TextScanner::Next(bool same_line) {
  SkipSpaceAndComments(same_line);
  token_line_ = line_;
  if (pos_ >= text_.size() || text_[pos_] == '\n') return {};
  const std::size_t start = pos_;
  while (pos_ < text_.size() && !IsSpace(text_[pos_]) && !(comment_ != '\0' && text_[pos_] == comment_)) {
    ++pos_;
  }
  return text_.substr(start, pos_ - start);
}

void TextScanner::SkipLine() {
  while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  if (pos_ < text_.size()) {
    ++pos_;
    ++line_;
  }
}

bool TextScanner::AtEnd() {
  SkipSpaceAndComments(false);
  return pos_ >= text_.size();
}

bool TextScanner::AtEndOfLine() {
  SkipSpaceAndComments(true);
  return pos_ >= text_.size() || text_[pos_] == '\n';
}

Status TextScanner::Error(std::string_view what) const {
  return Status::InvalidArgument(source_ + ":" + std::to_string(token_line_) + ": " + std::string(what));
}

Status TextScanner::Truncated(std::string_view what) const {
  return Status::InvalidArgument(source_ + ":" + std::to_string(line_) +
                                 ": unexpected end of file: " + std::string(what));
}

Status TextScanner::Missing(const std::string& what, bool same_line) const {
  if (same_line && pos_ < text_.size()) return Error("missing " + what);
  return Truncated("expected " + what);
}

Status TextScanner::OutOfRange(const std::string& what, std::int64_t v, std::int64_t lo, std::int64_t hi) const {
  return Error(what + " is " + std::to_string(v) + ", out of range [" + std::to_string(lo) + ", " + std::to_string(hi) +
               "]");
}

}  // namespace shapedb::engine
