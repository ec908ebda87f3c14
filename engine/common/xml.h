// Text for HTML, SVG and XML documents.
#pragma once

#include <string>
#include <string_view>

namespace shapedb::engine {

// text with &, <, >, " and ' replaced by their entities: safe inside element content and
// inside attribute values quoted either way.
[[nodiscard]] inline std::string XmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace shapedb::engine
