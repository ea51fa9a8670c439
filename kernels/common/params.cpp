#include "common/params.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "common/error.h"

namespace slamperf {
namespace {

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

std::vector<std::string> splitList(const std::string& text) {
  std::string body = trim(text);
  // Accept YAML/JSON-style brackets around a list.
  if (body.size() >= 2 && body.front() == '[' && body.back() == ']') body = body.substr(1, body.size() - 2);
  std::vector<std::string> items;
  size_t start = 0;
  while (true) {
    const size_t comma = body.find(',', start);
    items.push_back(trim(body.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return items;
}

bool parseNumber(const std::string& text, double& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return errno == 0 && end == text.c_str() + text.size() && std::isfinite(out);
}

std::string formatNumber(double v, bool integral) {
  return integral ? fmt::format("{}", static_cast<long long>(v)) : fmt::format("{}", v);
}

// Levenshtein distance, for suggesting the parameter a typo meant.
size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

bool isListType(ParamType t) { return t == ParamType::integers || t == ParamType::reals; }
bool isIntegral(ParamType t) { return t == ParamType::integer || t == ParamType::integers; }

}  // namespace

std::string typeName(const ParamSpec& spec) {
  const std::string range = fmt::format("[{}, {}]", spec.min, spec.max);
  switch (spec.type) {
    case ParamType::integer: return "integer in " + range;
    case ParamType::real: return "number in " + range;
    case ParamType::boolean: return "true or false";
    case ParamType::text: return "text";
    case ParamType::choice: return "one of " + fmt::format("{}", fmt::join(spec.choices, ", "));
    case ParamType::integers:
    case ParamType::reals: {
      std::string count = "list of";
      if (!spec.lengths.empty()) {
        std::vector<std::string> n;
        for (size_t l : spec.lengths) n.push_back(std::to_string(l));
        count = fmt::format("{}", fmt::join(n, " or "));
      }
      return fmt::format("{} {} in {}", count, spec.type == ParamType::integers ? "integers" : "numbers", range);
    }
  }
  return "";
}

ParamSet::ParamSet(std::vector<ParamSpec> specs) : specs_(std::move(specs)) {
  for (const auto& s : specs_) set(s.name, s.defaultValue, "default of");
}

const ParamSpec& ParamSet::spec(const std::string& key) const {
  for (const auto& s : specs_)
    if (s.name == key) return s;
  const ParamSpec* closest = nullptr;
  size_t best = std::string::npos;
  for (const auto& s : specs_) {
    const size_t d = editDistance(key, s.name);
    if (d < best) best = d, closest = &s;
  }
  if (closest && best <= std::max<size_t>(2, key.size() / 4))
    throw Error(fmt::format("unknown parameter '{}' (did you mean '{}'? `slamperf list` shows them all)", key,
                            closest->name));
  std::vector<std::string> names;
  for (const auto& s : specs_) names.push_back(s.name);
  throw Error(fmt::format("unknown parameter '{}' (known: {})", key, fmt::join(names, ", ")));
}

bool ParamSet::has(const std::string& key) const { return values_.count(key) != 0; }

void ParamSet::set(const std::string& key, const std::string& rawText, const std::string& where) {
  const std::string prefix = where.empty() ? "" : where + ": ";
  const ParamSpec* s = nullptr;
  try {
    s = &spec(key);
  } catch (const Error& e) {
    throw Error(prefix + e.what());
  }
  const std::string text = trim(rawText);
  auto fail = [&](const std::string& why) {
    return Error(fmt::format("{}parameter '{}' = '{}': {}; expected {}", prefix, key, text, why, typeName(*s)));
  };
  Value v;
  switch (s->type) {
    case ParamType::boolean: {
      std::string lower = text;
      std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
      if (lower == "true" || lower == "yes" || lower == "on" || lower == "1") v.numbers = {1};
      else if (lower == "false" || lower == "no" || lower == "off" || lower == "0") v.numbers = {0};
      else throw fail("not a boolean");
      v.text = v.numbers[0] != 0 ? "true" : "false";
      break;
    }
    case ParamType::text:
      v.text = text;
      break;
    case ParamType::choice:
      if (std::find(s->choices.begin(), s->choices.end(), text) == s->choices.end()) throw fail("not a valid choice");
      v.text = text;
      break;
    default: {
      // An empty list is written as nothing (or []), allowed where the lengths include 0.
      const bool emptyList = isListType(s->type) && (text.empty() || text == "[]");
      const std::vector<std::string> items =
          emptyList ? std::vector<std::string>{} : isListType(s->type) ? splitList(text) : std::vector<std::string>{text};
      if (!isListType(s->type) && text.find(',') != std::string::npos) throw fail("a single value is needed");
      for (const auto& item : items) {
        double number;
        if (!parseNumber(item, number)) throw fail(fmt::format("'{}' is not a number", item));
        if (isIntegral(s->type) && number != std::floor(number))
          throw fail(fmt::format("'{}' is not a whole number", item));
        if (number < s->min || number > s->max) throw fail(fmt::format("{} is out of range", item));
        v.numbers.push_back(number);
      }
      if (isListType(s->type) && s->lengths.empty() && v.numbers.empty()) throw fail("an empty list");
      if (isListType(s->type) && !s->lengths.empty()) {
        const bool broadcast = v.numbers.size() == 1 && s->lengths.size() == 1;
        if (broadcast) v.numbers.assign(s->lengths[0], v.numbers[0]);
        if (std::find(s->lengths.begin(), s->lengths.end(), v.numbers.size()) == s->lengths.end())
          throw fail(fmt::format("{} values given", v.numbers.size()));
      }
      if (s->check)
        if (const std::string problem = s->check(v.numbers); !problem.empty())
          throw Error(fmt::format("{}parameter '{}' = '{}': {}", prefix, key, text, problem));
      std::vector<std::string> parts;
      for (double n : v.numbers) parts.push_back(formatNumber(n, isIntegral(s->type)));
      v.text = fmt::format("{}", fmt::join(parts, ","));
    }
  }
  values_[key] = std::move(v);
}

double ParamSet::real(const std::string& key) const { return values_.at(spec(key).name).numbers.at(0); }
int ParamSet::integer(const std::string& key) const { return static_cast<int>(real(key)); }
bool ParamSet::boolean(const std::string& key) const { return real(key) != 0; }
const std::string& ParamSet::choice(const std::string& key) const { return values_.at(spec(key).name).text; }
std::vector<double> ParamSet::reals(const std::string& key) const { return values_.at(spec(key).name).numbers; }
std::vector<int> ParamSet::integers(const std::string& key) const {
  const auto& n = values_.at(spec(key).name).numbers;
  return std::vector<int>(n.begin(), n.end());
}
std::string ParamSet::text(const std::string& key) const { return values_.at(spec(key).name).text; }

bool ParamSet::isDefault(const std::string& key) const {
  ParamSet defaults({spec(key)});
  return defaults.text(key) == text(key);
}

}  // namespace slamperf
