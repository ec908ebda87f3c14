#include "api/eval_methods.h"

#include <charconv>
#include <cmath>
#include <limits>

#include "shapedb/fields.h"

namespace shapedb {
namespace {

constexpr const char* kPdsSuffixes =
    "-random, -unlikely, -midlikely, -predicted, -nodistinct, -l2, -scale1, -fast[<N>], -f<N>, -k<N>, -maxrank<R>, -alpha<A>, -gamma<G>, -dw<B>, -miss<P>, "
    "-radius<T>, -normal<T>, -length<T>, -orient<T>, -spacing<S>, -exhaustive, -c<N>, -cn<N>, -cp<N>, -rtd<N>, -hsd, "
    "-fsd, "
    "-sw<W>:<W>:...";

Status Unknown(std::string_view name) {
  return Status::InvalidArgument("unknown method '" + std::string(name) +
                                 "' (ghsd, d2, shells, local-l2[-distinct|-random|-likely][@scale], or pds with any "
                                 "of " +
                                 kPdsSuffixes + ")");
}

// The digits at the front of text as an int (its field's bounds are checked once the whole name
// is read); `used` gets how many characters they took (0 when text does not start with a digit).
Result<int> LeadingInt(std::string_view text, std::string_view method, const char* what, std::size_t* used) {
  constexpr long long lo = 0, hi = std::numeric_limits<int>::max();
  std::size_t digits = 0;
  while (digits < text.size() && text[digits] >= '0' && text[digits] <= '9') ++digits;
  *used = digits;
  long long value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + digits, value);
  if (digits == 0 || ec == std::errc::invalid_argument || end != text.data() + digits) {
    return Status::InvalidArgument("method '" + std::string(method) + "': " + what + " needs a number");
  }
  if (ec == std::errc::result_out_of_range || value < lo || value > hi) {
    return Status::InvalidArgument("method '" + std::string(method) + "': " + what + " " +
                                   std::string(text.substr(0, digits)) + " is out of range (" + std::to_string(lo) +
                                   " to " + std::to_string(hi) + ")");
  }
  return static_cast<int>(value);
}

// A whole non-negative, finite decimal number.
Result<double> Number(std::string_view text, std::string_view method, const char* what) {
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec == std::errc::invalid_argument || end != text.data() + text.size()) {
    return Status::InvalidArgument("method '" + std::string(method) + "': " + what + " '" + std::string(text) +
                                   "' is not a number");
  }
  if (ec == std::errc::result_out_of_range || !std::isfinite(value) || value < 0) {
    return Status::InvalidArgument("method '" + std::string(method) + "': " + what + " '" + std::string(text) +
                                   "' is out of range (a non-negative number)");
  }
  return value;
}

// The suffixes that set a decimal field of QueryOptions.
struct DecimalSuffix {
  const char* suffix;
  double QueryOptions::*field;
};
constexpr DecimalSuffix kDecimalSuffixes[] = {
    {"-maxrank", &QueryOptions::max_rank},       {"-alpha", &QueryOptions::alpha_rank},
    {"-gamma", &QueryOptions::gamma_rank},       {"-dw", &QueryOptions::distinction_weight},
    {"-miss", &QueryOptions::missing_cost},      {"-radius", &QueryOptions::max_radius},
    {"-normal", &QueryOptions::max_normal},      {"-length", &QueryOptions::max_length},
    {"-orient", &QueryOptions::max_orientation}, {"-spacing", &QueryOptions::min_length}};

// The decimal suffix `rest` starts with, removed from it; null when it starts with none.
const DecimalSuffix* TakeDecimalSuffix(std::string_view& rest) {
  for (const DecimalSuffix& d : kDecimalSuffixes) {
    const std::string_view suffix(d.suffix);
    if (rest.substr(0, suffix.size()) == suffix) {
      rest.remove_prefix(suffix.size());
      return &d;
    }
  }
  return nullptr;
}

// The selection suffix `rest` starts with (its name), removed from it; null when none.
const char* TakeSelection(std::string_view& rest) {
  for (const char* selection : {"random", "unlikely", "midlikely", "predicted"}) {
    const std::string suffix = std::string("-") + selection;
    if (rest.substr(0, suffix.size()) == suffix) {
      rest.remove_prefix(suffix.size());
      return selection;
    }
  }
  return nullptr;
}

// The pds method `name`'s query options and descriptor into *m.
Status ParsePds(std::string_view name, MatchingMethod* m) {
  QueryOptions& o = m->pds;
  const auto set_descriptor = [&](DescriptorType d) {
    if (m->descriptor) {
      return Status::InvalidArgument("method '" + std::string(name) + "': name its descriptor once (-hsd or -fsd)");
    }
    m->descriptor = d;
    return Status::OK();
  };
  std::string_view rest = name.substr(3);
  const auto take = [&](std::string_view prefix) {
    if (rest.substr(0, prefix.size()) != prefix) return false;
    rest.remove_prefix(prefix.size());
    return true;
  };
  while (!rest.empty()) {
    std::size_t used = 0;
    if (take("-nodistinct")) {
      o.distinct = false;
    } else if (const char* selection = TakeSelection(rest)) {
      if (!m->selection.empty()) {
        return Status::InvalidArgument("method '" + std::string(name) +
                                       "': name one selection (-random, -unlikely, -midlikely or -predicted)");
      }
      m->selection = selection;
    } else if (take("-hsd")) {
      SHAPEDB_RETURN_IF_ERROR(set_descriptor(DescriptorType::kHsd));
    } else if (take("-fsd")) {
      SHAPEDB_RETURN_IF_ERROR(set_descriptor(DescriptorType::kFsd));
    } else if (take("-l2")) {
      o.use_rank = false;
    } else if (take("-scale1")) {
      o.scales = {1.0};
    } else if (take("-exhaustive")) {
      o.exhaustive = true;
    } else if (take("-sw")) {
      // -sw<W>:<W>:...: one weight per scale of the database, colon-separated, running to the
      // next suffix.
      const std::size_t end = rest.find('-');
      const std::string_view list = rest.substr(0, end);
      o.scale_weights.clear();
      for (std::size_t from = 0; from <= list.size();) {
        const std::size_t colon = std::min(list.find(':', from), list.size());
        SHAPEDB_ASSIGN_OR_RETURN(const double w, Number(list.substr(from, colon - from), name, "-sw"));
        o.scale_weights.push_back(w);
        from = colon + 1;
      }
      rest.remove_prefix(end == std::string_view::npos ? rest.size() : end);
    } else if (rest.size() > 3 && (rest.substr(0, 3) == "-cn" || rest.substr(0, 3) == "-cp") && rest[3] >= '0' &&
               rest[3] <= '9') {
      const bool neighbors = rest[2] == 'n';
      rest.remove_prefix(3);
      SHAPEDB_ASSIGN_OR_RETURN(
          const int v, LeadingInt(rest, name, neighbors ? "-cn" : "-cp", &used));
      (neighbors ? o.candidate_neighbors : o.candidate_probes) = v;
      rest.remove_prefix(used);
    } else if (rest.size() > 4 && rest.substr(0, 4) == "-rtd" && rest[4] >= '0' && rest[4] <= '9') {
      // -rtd<N>: a held-out query's RTDs always sampled, N meshes beside its candidates.
      rest.remove_prefix(4);
      SHAPEDB_ASSIGN_OR_RETURN(o.rtd_sample, LeadingInt(rest, name, "-rtd", &used));
      o.rtd_sample_from = 0;
      rest.remove_prefix(used);
    } else if (rest.size() > 2 && rest.substr(0, 2) == "-c" && rest[2] >= '0' && rest[2] <= '9') {
      rest.remove_prefix(2);
      SHAPEDB_ASSIGN_OR_RETURN(o.candidates, LeadingInt(rest, name, "-c", &used));
      rest.remove_prefix(used);
    } else if (take("-fast")) {
      // -fast: the default number of query features per scale; -fast<N>: N of them.
      o.fast = true;
      if (!rest.empty() && rest[0] >= '0' && rest[0] <= '9') {
        SHAPEDB_ASSIGN_OR_RETURN(o.fast_features, LeadingInt(rest, name, "-fast", &used));
        rest.remove_prefix(used);
      }
    } else if (const DecimalSuffix* decimal = TakeDecimalSuffix(rest)) {
      // A decimal number, which runs to the next suffix.
      const std::size_t end = rest.find('-');
      double& field = o.*(decimal->field);
      SHAPEDB_ASSIGN_OR_RETURN(field, Number(rest.substr(0, end), name, decimal->suffix));
      rest.remove_prefix(end == std::string_view::npos ? rest.size() : end);
    } else if (rest.size() > 2 && rest.substr(0, 2) == "-k" && rest[2] >= '0' && rest[2] <= '9') {
      rest.remove_prefix(2);
      SHAPEDB_ASSIGN_OR_RETURN(o.k, LeadingInt(rest, name, "-k", &used));
      rest.remove_prefix(used);
    } else if (rest.size() > 2 && rest.substr(0, 2) == "-f" && rest[2] >= '0' && rest[2] <= '9') {
      rest.remove_prefix(2);
      SHAPEDB_ASSIGN_OR_RETURN(o.max_target_features, LeadingInt(rest, name, "-f", &used));
      rest.remove_prefix(used);
    } else {
      const std::size_t next = rest.find('-', 1);
      return Status::InvalidArgument("method '" + std::string(name) + "': unknown suffix '" +
                                     std::string(rest.substr(0, next)) + "' (pds takes " + kPdsSuffixes + ")");
    }
  }
  return Status::OK();
}

}  // namespace

TargetSelection SelectionOf(const MatchingMethod& m) {
  if (m.selection == "unlikely") return TargetSelection::kUnlikely;
  if (m.selection == "midlikely") return TargetSelection::kMidLikely;
  if (m.selection == "predicted") return TargetSelection::kPredicted;
  return TargetSelection::kRandom;
}

Result<MatchingMethod> ParseMatchingMethod(std::string_view name) {
  MatchingMethod m;
  if (name.substr(0, 3) == "pds") {
    m.kind = MatchingMethod::Kind::kPds;
    SHAPEDB_RETURN_IF_ERROR(ParsePds(name, &m));
    // The numbers within their fields' bounds: the one definition of them.
    SHAPEDB_RETURN_IF_ERROR(fields::Validate(m.pds).WithContext("method '" + std::string(name) + "'"));
    return m;
  }
  std::string_view base = name;
  if (const std::size_t at = name.find('@'); at != std::string_view::npos) {
    base = name.substr(0, at);
    SHAPEDB_ASSIGN_OR_RETURN(m.scale, Number(name.substr(at + 1), name, "the scale after '@'"));
  }
  if (base == "ghsd" || base == "d2" || base == "shells") {
    if (base.size() != name.size()) return Unknown(name);  // global methods take no scale
    m.global = std::string(base);
    return m;
  }
  if (base == "local-l2") {
    m.kind = MatchingMethod::Kind::kLocalL2;
    return m;
  }
  for (const char* t : {"distinct", "random", "likely"}) {
    if (base == std::string("local-l2-") + t) {
      m.kind = MatchingMethod::Kind::kLocalL2;
      m.targets = t;
      return m;
    }
  }
  return Unknown(name);
}

}  // namespace shapedb
