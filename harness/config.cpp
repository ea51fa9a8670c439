#include "config.h"

#include <cerrno>
#include <cstdlib>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "common/error.h"
#include "input_file.h"

namespace slamperf {
namespace {

const char* const kTopLevelKeys = "set, backend, dataset, frames, warmup, params";

std::string origin(const std::string& path, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.is_null() ? path : fmt::format("{}:{}", path, mark.line + 1);
}

std::string kindName(const YAML::Node& node) {
  if (node.IsMap()) return "a map";
  if (node.IsSequence()) return "a list";
  if (node.IsNull()) return "nothing";
  return "'" + node.Scalar() + "'";
}

std::string scalarText(const YAML::Node& node, const std::string& where, const std::string& key) {
  if (!node.IsScalar())
    throw Error(fmt::format("{}: '{}' must be a single value, found {}", where, key, kindName(node)));
  return node.Scalar();
}

size_t countValue(const YAML::Node& node, const std::string& where, const std::string& key, size_t min) {
  return parseCount(scalarText(node, where, key), fmt::format("{}: '{}'", where, key), min);
}

// A parameter value: a scalar as written, a list of scalars as a comma list, nothing as "".
std::string paramValueText(const YAML::Node& value, const std::string& where, const std::string& key) {
  if (value.IsNull()) return "";
  if (value.IsScalar()) return value.Scalar();
  std::string joined;
  for (const auto& item : value) {
    if (!item.IsScalar())
      throw Error(fmt::format("{}: parameter '{}': list items must be single values, found {}",
                              origin(where, item), key, kindName(item)));
    joined += (joined.empty() ? "" : ",") + item.Scalar();
  }
  return joined;
}

void flattenParams(const YAML::Node& map, const std::string& prefix, const std::string& path,
                   std::vector<ParamAssignment>& out) {
  for (const auto& entry : map) {
    const std::string where = origin(path, entry.first);
    if (!entry.first.IsScalar()) throw Error(fmt::format("{}: parameter names must be plain text", where));
    const std::string key = prefix.empty() ? entry.first.Scalar() : prefix + "." + entry.first.Scalar();
    const YAML::Node& value = entry.second;
    if (value.IsMap()) {
      if (value.size() == 0) throw Error(fmt::format("{}: parameter group '{}' is empty", where, key));
      flattenParams(value, key, path, out);
    } else {
      out.push_back({key, paramValueText(value, path, key), where});
    }
  }
}

}  // namespace

ConfigFile parseConfigText(const std::string& text, const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(
        fmt::format("{}:{}: YAML syntax error: {}", path, e.mark.is_null() ? 1 : e.mark.line + 1, e.msg));
  }
  ConfigFile config;
  config.path = path;
  if (root.IsNull()) return config;  // an empty file sets nothing
  if (!root.IsMap())
    throw Error(fmt::format("{}: expected a map of settings ({}), found {}", origin(path, root),
                            kTopLevelKeys, kindName(root)));
  for (const auto& entry : root) {
    const std::string where = origin(path, entry.first);
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : "";
    const YAML::Node& value = entry.second;
    if (key == "set")
      config.set = scalarText(value, where, key);
    else if (key == "backend")
      config.backend = scalarText(value, where, key);
    else if (key == "dataset")
      config.dataset = scalarText(value, where, key);
    else if (key == "frames")
      config.frames = countValue(value, where, key, 1);
    else if (key == "warmup")
      config.warmup = countValue(value, where, key, 0);
    else if (key == "params") {
      if (value.IsNull()) continue;
      if (!value.IsMap())
        throw Error(fmt::format("{}: 'params' must be a map, found {}", where, kindName(value)));
      flattenParams(value, "", path, config.params);
    } else {
      throw Error(fmt::format("{}: unknown key '{}' (known: {})", where, key, kTopLevelKeys));
    }
  }
  return config;
}

ConfigFile loadConfigFile(const std::string& path) { return parseConfigText(readInputFile(path), path); }

size_t parseCount(const std::string& text, const std::string& what, size_t min) {
  errno = 0;
  char* end = nullptr;
  const unsigned long long n = std::strtoull(text.c_str(), &end, 10);
  const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
  if (!digits || errno != 0 || end != text.c_str() + text.size() || n < min)
    throw Error(fmt::format("{} = '{}': expected a whole number >= {}", what, text, min));
  return size_t(n);
}

ParamAssignment parseParamArgument(const std::string& argument) {
  const size_t eq = argument.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error(fmt::format("--param '{}': expected key=value (e.g. volume.resolution=128)", argument));
  std::string key = argument.substr(0, eq);
  while (!key.empty() && (key.back() == ' ' || key.back() == '\t')) key.pop_back();
  return {key, argument.substr(eq + 1), "--param"};
}

void applyParams(ParamSet& params, const std::vector<ParamAssignment>& assignments) {
  for (const auto& a : assignments) params.set(a.key, a.value, a.where);
}

}  // namespace slamperf
