// The parts of an HTTP request the routes read, decoded from the wire form: the target's path
// and query string, url-encoded forms and multipart/form-data bodies. Independent of the
// connection layer (http_server.cc), so that the tests and the fuzzer call them directly.
#pragma once

#include <map>
#include <string>
#include <string_view>

#include "server/routes.h"

namespace shapedb::server {

// Percent-decodes a request path. InvalidArgument for a malformed escape, and for a NUL or any
// other control byte (decoded or not): a path with one names no file and no route (a NUL once
// truncated "/app.js%00.html" to a name it did not say).
[[nodiscard]] Result<std::string> DecodePath(std::string_view raw);

// Adds the fields of an application/x-www-form-urlencoded text (a query string or a form body:
// "a=1&b=x+y", '+' a space) to `params`. InvalidArgument for a malformed escape.
[[nodiscard]] Status ParseUrlEncoded(std::string_view text, std::multimap<std::string, std::string>* params);

// Splits a multipart/form-data body (RFC 7578) whose Content-Type is `content_type`: parts
// with a file name go to `uploads`, the others to `params`. InvalidArgument when the type
// names no boundary or the body is not framed by it.
[[nodiscard]] Status ParseMultipart(std::string_view content_type, std::string_view body,
                                    std::multimap<std::string, std::string>* params,
                                    std::multimap<std::string, Request::Upload>* uploads);

// Fills request->path and request->params from a request target ("/api/query?id=3&top=5").
[[nodiscard]] Status ParseTarget(std::string_view target, Request* request);

// Reads request->body into params or uploads by its Content-Type (request->headers, names in
// lower case): url-encoded forms and multipart bodies; any other type is left as the body.
[[nodiscard]] Status ParseBody(Request* request);

}  // namespace shapedb::server
