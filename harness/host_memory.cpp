#include "host_memory.h"

#include <sys/resource.h>

#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace slamperf {
namespace {

// A "Key:   123 kB" line of a /proc file, in bytes.
std::optional<uint64_t> procKilobytes(const char* file, const std::string& key) {
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    if (line.compare(0, key.size() + 1, key + ":") != 0) continue;
    std::istringstream fields(line.substr(key.size() + 1));
    uint64_t kilobytes = 0;
    if (fields >> kilobytes) return kilobytes * 1024;
  }
  return std::nullopt;
}

// The room left under a resource limit, given what the process already uses of it.
std::optional<uint64_t> roomUnderLimit(int resource, const std::string& usedKey) {
  rlimit limit{};
  if (getrlimit(resource, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return std::nullopt;
  const uint64_t used = procKilobytes("/proc/self/status", usedKey).value_or(0);
  return used < limit.rlim_cur ? uint64_t(limit.rlim_cur) - used : 0;
}

void keepSmaller(std::optional<HostMemory>& best, std::optional<uint64_t> bytes, const char* source) {
  if (bytes && (!best || *bytes < best->availableBytes)) best = HostMemory{*bytes, source};
}

}  // namespace

std::optional<HostMemory> availableHostMemory() {
  std::optional<HostMemory> best;
  keepSmaller(best, procKilobytes("/proc/meminfo", "MemAvailable"), "MemAvailable in /proc/meminfo");
  keepSmaller(best, roomUnderLimit(RLIMIT_AS, "VmSize"), "under the address-space limit, RLIMIT_AS");
  keepSmaller(best, roomUnderLimit(RLIMIT_DATA, "VmData"), "under the data limit, RLIMIT_DATA");
  return best;
}

std::string formatBytes(uint64_t bytes) {
  if (bytes >= 1000000000) return fmt::format("{:.1f} GB", bytes / 1e9);
  if (bytes >= 1000000) return fmt::format("{:.0f} MB", bytes / 1e6);
  return fmt::format("{:.0f} kB", bytes / 1e3);
}

}  // namespace slamperf
