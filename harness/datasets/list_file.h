// The line-based text files of datasets (TUM's rgb.txt, depth.txt, groundtruth.txt,
// associations.txt; camera.txt): whitespace-separated fields, blank lines and '#' comments ignored.
#pragma once

#include <cstddef>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "common/error.h"
#include "input_file.h"

namespace slamperf {

std::vector<std::string_view> splitFields(std::string_view line);

// A finite number, the whole token.
bool parseNumber(std::string_view token, double& value);

// "<file>:<line>: expected <expected>, found '<the fields>'" (shown printable, at most 80
// characters); `expected` e.g. "'timestamp filename'".
Error malformedLine(const std::string& file, size_t line, const std::string& expected,
                    const std::vector<std::string_view>& fields);

[[noreturn]] void throwReadError(const std::string& file);  // with errno's reason

// Calls `onLine(fields, lineNumber)` for each line that is not blank or a '#' comment; returns how
// many there were. An unreadable file is an Error with the system's reason.
template <class OnLine>
size_t forEachDataLine(const std::string& file, OnLine onLine) {
  std::ifstream in = openInputStream(file);
  std::string line;
  size_t dataLines = 0;
  for (size_t number = 1; std::getline(in, line); ++number) {
    const std::vector<std::string_view> fields = splitFields(line);
    if (fields.empty() || fields[0][0] == '#') continue;
    ++dataLines;
    onLine(fields, number);
  }
  if (in.bad()) throwReadError(file);
  return dataLines;
}

// Lists are in time order. A line earlier than the one before means lines were shuffled or files
// merged, and a repeated time a duplicated line: read in file order, either would run time
// backwards or feed a frame twice, so both are an Error naming the line.
class TimeOrder {
 public:
  explicit TimeOrder(std::string file) : file_(std::move(file)) {}
  // `written`: the timestamp as the file writes it, for the message.
  void check(double time, std::string_view written, size_t line);

 private:
  std::string file_;
  double previousTime_ = 0;
  std::string previousWritten_;
  size_t previousLine_ = 0;  // 0: none yet
};

}  // namespace slamperf
