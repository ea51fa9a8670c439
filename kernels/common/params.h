// Algorithm parameters as data: each has a name, a type, a default, a range and a description,
// declared once with its kernel set. A ParamSet holds validated values; setting an unknown key,
// a value of the wrong type or one out of range throws slamperf::Error naming the key.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace slamperf {

enum class ParamType {
  integer,   // a whole number in [min, max]
  real,      // a number in [min, max]
  boolean,   // true/false (also yes/no, on/off, 1/0)
  choice,    // one of `choices`
  integers,  // a comma-separated list of whole numbers, each in [min, max]
  reals,     // a comma-separated list of numbers, each in [min, max]
  text,      // any text (e.g. a device name)
};

struct ParamSpec {
  std::string name;
  ParamType type;
  std::string defaultValue;  // as text, in the same syntax a user writes
  double min = 0, max = 0;   // for numeric types, inclusive
  std::string description;
  std::vector<std::string> choices = {};  // for choice
  // For lists: the allowed lengths (empty: any length >= 1). A single value given for a list of
  // fixed length 3 is repeated (volume.resolution=128 means 128,128,128).
  std::vector<size_t> lengths = {};
  // A condition beyond the range, on all the numbers together: returns why they are invalid, or
  // nothing when they are valid (the camera's focal lengths must be positive).
  std::function<std::string(const std::vector<double>&)> check = {};
};

std::string typeName(const ParamSpec& spec);  // "integer in [1, 8]", "3 numbers in [0.1, 20]", ...

class ParamSet {
 public:
  explicit ParamSet(std::vector<ParamSpec> specs);

  // Parses and validates `text` for `key`. `where` prefixes the error (e.g. "configs/a.yaml:12"
  // or "--param"). Throws slamperf::Error.
  void set(const std::string& key, const std::string& text, const std::string& where = "");
  bool has(const std::string& key) const;

  double real(const std::string& key) const;
  int integer(const std::string& key) const;
  bool boolean(const std::string& key) const;
  const std::string& choice(const std::string& key) const;
  std::vector<double> reals(const std::string& key) const;
  std::vector<int> integers(const std::string& key) const;

  // The canonical text of a value (what `set` accepted, normalised), for reports and configs.
  std::string text(const std::string& key) const;
  // Keys set differently from their default.
  bool isDefault(const std::string& key) const;
  const std::vector<ParamSpec>& specs() const { return specs_; }

 private:
  const ParamSpec& spec(const std::string& key) const;
  struct Value {
    std::vector<double> numbers;  // numeric types and booleans (0/1)
    std::string text;             // canonical text
  };
  std::vector<ParamSpec> specs_;
  std::map<std::string, Value> values_;
};

}  // namespace slamperf
