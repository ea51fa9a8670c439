#include "datasets/list_file.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace slamperf {

std::vector<std::string_view> splitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
  return fields;
}

bool parseNumber(std::string_view token, double& value) {
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end && std::isfinite(value);
}

namespace {

// What a line holds, fit for a one-line message: at most 80 characters, control and non-ASCII
// bytes as \xNN (a binary file listed as a text one must not garble the terminal).
std::string excerpt(const std::vector<std::string_view>& fields) {
  constexpr size_t kMaxShown = 80;
  const std::string joined = fmt::format("{}", fmt::join(fields, " "));
  std::string shown;
  for (size_t i = 0; i < joined.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(joined[i]);
    shown += c >= 0x20 && c < 0x7f ? std::string(1, char(c)) : fmt::format("\\x{:02x}", c);
  }
  return joined.size() > kMaxShown ? shown + "..." : shown;
}

}  // namespace

Error malformedLine(const std::string& file, size_t line, const std::string& expected,
                    const std::vector<std::string_view>& fields) {
  return Error(fmt::format("{}:{}: expected {}, found '{}'", file, line, expected, excerpt(fields)));
}

void throwReadError(const std::string& file) {
  throw Error(fmt::format("{}: read error: {}", file, errno ? std::strerror(errno) : "unknown reason"));
}

void TimeOrder::check(double time, std::string_view written, size_t line) {
  if (previousLine_ && time < previousTime_) {
    throw Error(
        fmt::format("{}:{}: timestamp {} is earlier than line {}'s {} (the list must be in time order)",
                    file_, line, written, previousLine_, previousWritten_));
  }
  if (previousLine_ && time == previousTime_) {
    throw Error(fmt::format("{}:{}: timestamp {} repeats line {}'s (a duplicated line?)", file_, line,
                            written, previousLine_));
  }
  previousTime_ = time;
  previousWritten_ = written;
  previousLine_ = line;
}

}  // namespace slamperf
