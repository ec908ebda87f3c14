#include "frontend/params.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

namespace shapedb::frontend {

Status ParseInt(const std::string& name, const std::string& text, int* out) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  if (ec != std::errc() || end != text.data() + text.size()) {
    return Status::InvalidArgument("parameter " + name + ": '" + text + "' is not an integer in range");
  }
  return Status::OK();
}

Status ParseU64(const std::string& name, const std::string& text, std::uint64_t* out) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  if (ec != std::errc() || end != text.data() + text.size()) {
    return Status::InvalidArgument("parameter " + name + ": '" + text + "' is not a non-negative integer in range");
  }
  return Status::OK();
}

Status ParseDouble(const std::string& name, const std::string& text, double* out) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *out);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(*out)) {
    return Status::InvalidArgument("parameter " + name + ": '" + text + "' is not a finite number");
  }
  return Status::OK();
}

Status ParseBool(const std::string& name, const std::string& text, bool* out) {
  if (text == "true" || text == "1" || text.empty()) {
    *out = true;
  } else if (text == "false" || text == "0") {
    *out = false;
  } else {
    return Status::InvalidArgument("parameter " + name + ": '" + text + "' is not true, false, 1 or 0");
  }
  return Status::OK();
}

Status ParseQueryParams(const std::multimap<std::string, std::string>& params, const std::set<std::string>& others,
                        QueryOptions* o) {
  static const std::pair<const char*, int QueryOptions::*> kInts[] = {
      {"top", &QueryOptions::top},
      {"k", &QueryOptions::k},
      {"fast_features", &QueryOptions::fast_features},
      {"max_target_features", &QueryOptions::max_target_features},
      {"candidates", &QueryOptions::candidates},
      {"candidate_neighbors", &QueryOptions::candidate_neighbors},
      {"candidate_probes", &QueryOptions::candidate_probes}};
  static const std::pair<const char*, double QueryOptions::*> kDoubles[] = {
      {"max_rank", &QueryOptions::max_rank},
      {"alpha_rank", &QueryOptions::alpha_rank},
      {"gamma_rank", &QueryOptions::gamma_rank},
      {"distinction_weight", &QueryOptions::distinction_weight},
      {"missing_cost", &QueryOptions::missing_cost},
      {"max_radius", &QueryOptions::max_radius},
      {"max_normal", &QueryOptions::max_normal},
      {"max_length", &QueryOptions::max_length},
      {"max_orientation", &QueryOptions::max_orientation},
      {"min_length", &QueryOptions::min_length}};
  static const std::pair<const char*, bool QueryOptions::*> kBools[] = {{"fast", &QueryOptions::fast},
                                                                        {"use_rank", &QueryOptions::use_rank},
                                                                        {"distinct", &QueryOptions::distinct},
                                                                        {"exhaustive", &QueryOptions::exhaustive}};
  for (const auto& [name, value] : params) {
    if (others.count(name) > 0) continue;
    bool known = false;
    for (const auto& [field, member] : kInts) {
      if (name == field) {
        SHAPEDB_RETURN_IF_ERROR(ParseInt(name, value, &(o->*member)));
        known = true;
      }
    }
    for (const auto& [field, member] : kDoubles) {
      if (name == field) {
        SHAPEDB_RETURN_IF_ERROR(ParseDouble(name, value, &(o->*member)));
        known = true;
      }
    }
    for (const auto& [field, member] : kBools) {
      if (name == field) {
        SHAPEDB_RETURN_IF_ERROR(ParseBool(name, value, &(o->*member)));
        known = true;
      }
    }
    if (name == "scales" || name == "scale_weights") {  // comma-separated
      std::vector<double>& list = name == "scales" ? o->scales : o->scale_weights;
      list.clear();
      std::stringstream in(value);
      for (std::string item; std::getline(in, item, ',');) {
        double v = 0;
        SHAPEDB_RETURN_IF_ERROR(ParseDouble(name, item, &v));
        list.push_back(v);
      }
      known = true;
    }
    if (name == "within_class") {
      o->within_class = value;
      known = true;
    }
    if (name == "within_ids") {  // comma-separated
      o->within_ids.clear();
      std::stringstream in(value);
      for (std::string item; std::getline(in, item, ',');) {
        std::uint64_t v = 0;
        SHAPEDB_RETURN_IF_ERROR(ParseU64(name, item, &v));
        o->within_ids.push_back(v);
      }
      known = true;
    }
    if (!known) return Status::InvalidArgument("unknown query parameter '" + name + "'");
  }
  if (o->top < 1 || o->top > 10000) return Status::InvalidArgument("parameter top: must be 1 to 10000");
  return Status::OK();
}

// A fixed-time comparison, so that the time a refusal takes tells nothing about the token.
bool SameToken(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff = static_cast<unsigned char>(diff | (x ^ y));
  }
  return diff == 0;
}

bool BearerTokenMatches(const std::string& authorization, const std::string& token) {
  const std::string prefix = "Bearer ";
  return !token.empty() && authorization.compare(0, prefix.size(), prefix) == 0 &&
         SameToken(authorization.substr(prefix.size()), token);
}

std::optional<DescriptorType> BuildDescriptorOf(const std::string& name) {
  if (name.empty()) return std::nullopt;
  return name == "fsd" ? DescriptorType::kFsd : DescriptorType::kHsd;
}

std::string BuildDescriptorHelp() {
  return std::string(
             "Descriptors distinction and priority-driven search use: hsd or fsd (default: the database's own; a "
             "first build takes ") +
         DescriptorTypeName(kDefaultDescriptor) + " when the database describes FSDs, else hsd)";
}

}  // namespace shapedb::frontend
