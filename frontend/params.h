// Request parameters and tokens as the front ends that take them as text (the HTTP servers) parse them:
// one definition of each value's syntax and of the query options' names, so that `shapedb
// serve` and `shapedb-mpi serve` take the same query strings.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "shapedb/shapedb.h"

namespace shapedb::frontend {

// One value named `name` (for the error): InvalidArgument unless the whole text is one.
[[nodiscard]] Status ParseInt(const std::string& name, const std::string& text, int* out);
[[nodiscard]] Status ParseU64(const std::string& name, const std::string& text, std::uint64_t* out);
// A finite number.
[[nodiscard]] Status ParseDouble(const std::string& name, const std::string& text, double* out);
// true, 1 or nothing; false or 0.
[[nodiscard]] Status ParseBool(const std::string& name, const std::string& text, bool* out);

// Every QueryOptions field, by its own name (scales and within_ids comma-separated); a name in
// `others` belongs to the request and is skipped, any other name is InvalidArgument. top must
// be 1 to 10000.
[[nodiscard]] Status ParseQueryParams(const std::multimap<std::string, std::string>& params,
                                      const std::set<std::string>& others, QueryOptions* o);

// A build's --descriptor value as the command lines take it: "hsd" or "fsd" (checked against
// kBuildDescriptorNames by the caller's parser), or empty for the database's own
// (BuildOptions::descriptor); and that option's help text.
inline const std::set<std::string> kBuildDescriptorNames = {"hsd", "fsd"};
[[nodiscard]] std::optional<DescriptorType> BuildDescriptorOf(const std::string& name);
[[nodiscard]] std::string BuildDescriptorHelp();

// Whether two tokens are equal, compared in fixed time (so that the time a refusal takes tells
// nothing about the token).
[[nodiscard]] bool SameToken(const std::string& a, const std::string& b);
// Whether an Authorization header's value is "Bearer <token>" with the server's token (never
// for an empty token): how the servers authorize writes.
[[nodiscard]] bool BearerTokenMatches(const std::string& authorization, const std::string& token);

}  // namespace shapedb::frontend
