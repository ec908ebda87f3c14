#include "server/http_request.h"

#include <algorithm>
#include <cctype>

namespace shapedb::server {
namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decodes `text`; '+' is a space when `plus_is_space` (forms, not paths).
Result<std::string> PercentDecode(std::string_view text, bool plus_is_space) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '%') {
      const int hi = i + 2 < text.size() ? HexValue(text[i + 1]) : -1;
      const int lo = i + 2 < text.size() ? HexValue(text[i + 2]) : -1;
      if (hi < 0 || lo < 0) return Status::InvalidArgument("malformed percent escape in the request");
      out.push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out.push_back(' ');
    } else {
      out.push_back(c);
    }
  }
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

// The parameter `name` of a header value such as `form-data; name="mesh"; filename="a.off"`
// (quoted or not; a quoted value may escape '"' and '\' with '\'); false when absent.
bool HeaderParameter(std::string_view value, std::string_view name, std::string* out) {
  // The value's segments between unquoted ';', the first (the type itself) skipped.
  std::size_t i = 0;
  bool first = true;
  while (i <= value.size()) {
    std::string key, parsed;
    bool in_key = true, quoted = false;
    for (; i < value.size(); ++i) {
      const char c = value[i];
      if (quoted) {
        if (c == '\\' && i + 1 < value.size()) {
          parsed.push_back(value[++i]);
        } else if (c == '"') {
          quoted = false;
        } else {
          parsed.push_back(c);
        }
      } else if (c == ';') {
        break;
      } else if (c == '=' && in_key) {
        in_key = false;
      } else if (c == '"' && !in_key) {
        quoted = true;
      } else if (in_key) {
        key.push_back(c);
      } else {
        parsed.push_back(c);
      }
    }
    ++i;  // past the ';'
    if (!first && !in_key && EqualsIgnoringCase(Trim(key), name)) {
      *out = std::string(Trim(parsed));
      return true;
    }
    first = false;
  }
  return false;
}

}  // namespace

Result<std::string> DecodePath(std::string_view raw) {
  Result<std::string> path = PercentDecode(raw, false);
  if (!path.ok()) return path;
  for (const char c : *path) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) return Status::InvalidArgument("the request path has a control character");
  }
  return path;
}

Status ParseUrlEncoded(std::string_view text, std::multimap<std::string, std::string>* params) {
  while (!text.empty()) {
    const std::size_t amp = text.find('&');
    const std::string_view field = text.substr(0, amp);
    text = amp == std::string_view::npos ? std::string_view() : text.substr(amp + 1);
    if (field.empty()) continue;
    const std::size_t eq = field.find('=');
    Result<std::string> key = PercentDecode(field.substr(0, eq), true);
    if (!key.ok()) return key.status();
    Result<std::string> value = PercentDecode(eq == std::string_view::npos ? "" : field.substr(eq + 1), true);
    if (!value.ok()) return value.status();
    params->emplace(std::move(*key), std::move(*value));
  }
  return Status::OK();
}

Status ParseMultipart(std::string_view content_type, std::string_view body,
                      std::multimap<std::string, std::string>* params,
                      std::multimap<std::string, Request::Upload>* uploads) {
  std::string boundary;
  if (!HeaderParameter(content_type, "boundary", &boundary) || boundary.empty() || boundary.size() > 200) {
    return Status::InvalidArgument("multipart/form-data without a boundary");
  }
  const Status malformed = Status::InvalidArgument("malformed multipart/form-data body");
  const std::string delimiter = "--" + boundary;
  // The first delimiter (after any preamble), then parts, each ended by CRLF and the delimiter.
  std::size_t at = body.substr(0, delimiter.size()) == delimiter ? 0 : body.find("\r\n" + delimiter);
  if (at == std::string_view::npos) return malformed;
  at += at == 0 ? delimiter.size() : delimiter.size() + 2;
  const std::string next_delimiter = "\r\n" + delimiter;
  while (true) {
    if (body.substr(at, 2) == "--") return Status::OK();  // the closing delimiter
    // Transport padding, then the line break that ends the delimiter line.
    while (at < body.size() && (body[at] == ' ' || body[at] == '\t')) ++at;
    if (body.substr(at, 2) != "\r\n") return malformed;
    at += 2;
    const std::size_t headers_end = body.find("\r\n\r\n", at);
    if (headers_end == std::string_view::npos) return malformed;
    std::string name, filename;
    bool named = false, has_filename = false;
    for (std::string_view headers = body.substr(at, headers_end - at); !headers.empty();) {
      const std::size_t eol = headers.find("\r\n");
      const std::string_view line = headers.substr(0, eol);
      headers = eol == std::string_view::npos ? std::string_view() : headers.substr(eol + 2);
      const std::size_t colon = line.find(':');
      if (colon == std::string_view::npos) return malformed;
      if (!EqualsIgnoringCase(Trim(line.substr(0, colon)), "content-disposition")) continue;
      const std::string_view value = Trim(line.substr(colon + 1));
      named = HeaderParameter(value, "name", &name);
      has_filename = HeaderParameter(value, "filename", &filename);
    }
    if (!named) return malformed;
    const std::size_t content_start = headers_end + 4;
    const std::size_t content_end = body.find(next_delimiter, content_start);
    if (content_end == std::string_view::npos) return malformed;
    std::string content(body.substr(content_start, content_end - content_start));
    if (has_filename) {
      uploads->emplace(std::move(name), Request::Upload{std::move(filename), std::move(content)});
    } else {
      params->emplace(std::move(name), std::move(content));
    }
    at = content_end + next_delimiter.size();
  }
}

Status ParseTarget(std::string_view target, Request* request) {
  const std::size_t q = target.find('?');
  Result<std::string> path = DecodePath(target.substr(0, q));
  if (!path.ok()) return path.status();
  if (path->empty() || path->front() != '/') return Status::InvalidArgument("the request target is not a path");
  request->path = std::move(*path);
  if (q == std::string_view::npos) return Status::OK();
  return ParseUrlEncoded(target.substr(q + 1), &request->params);
}

Status ParseBody(Request* request) {
  auto it = request->headers.find("content-type");
  if (it == request->headers.end() || request->body.empty()) return Status::OK();
  const std::string_view type = Trim(std::string_view(it->second).substr(0, it->second.find(';')));
  if (EqualsIgnoringCase(type, "application/x-www-form-urlencoded")) {
    return ParseUrlEncoded(request->body, &request->params);
  }
  if (EqualsIgnoringCase(type, "multipart/form-data")) {
    return ParseMultipart(it->second, request->body, &request->params, &request->uploads);
  }
  return Status::OK();
}

}  // namespace shapedb::server
