// Test data into and out of a backend's memory, and output buffers poisoned before a kernel
// runs, so that an element the kernel does not write stays recognisable (testing/compare.h
// counts them).
#pragma once

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/device.h"
#include "common/types.h"

namespace slamperf::testkit {

// Poison patterns: as float, 0xA5A5A5A5 is -2.9e-16 and 0x5A5A5A5A is 1.5e16; as uchar4 their
// alpha is never 255; as int they are far from any count or code. No kernel writes them. The
// reference and the backend under test take different ones, so that an element both leave
// unwritten still differs. Not a NaN: 0xFF, the one byte that repeats into a float NaN, is
// opaque white as uchar4, which renderers write.
constexpr uint8_t kReferencePoison = 0xA5;
constexpr uint8_t kBackendPoison = 0x5A;

// Sets every byte of `buffer` to `byte`.
inline void fill(Buffer& buffer, uint8_t byte) {
  const std::vector<unsigned char> bytes(buffer.bytes(), byte);
  buffer.write(bytes.data());
}

// An image of `size` in the backend's memory, every byte `poison`.
template <class T>
DeviceImage<T> poisoned(SetKernels& kernels, uint2 size, uint8_t poison) {
  DeviceImage<T> image(kernels.device(), size);
  fill(image.buffer(), poison);
  return image;
}

template <class T>
bool isPoison(const T& value, uint8_t poison) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(&value);
  return std::all_of(bytes, bytes + sizeof(T), [&](unsigned char b) { return b == poison; });
}

// `host` uploaded into an image of `size`; a host vector of another size is the caller's mistake,
// reported before the upload would read past it.
template <class T>
DeviceImage<T> uploaded(SetKernels& kernels, const std::vector<T>& host, uint2 size) {
  DeviceImage<T> image(kernels.device(), size);
  if (host.size() != image.count())
    throw std::invalid_argument("uploaded: " + std::to_string(host.size()) + " elements for a " +
                                std::to_string(size.x) + "x" + std::to_string(size.y) + " image");
  image.upload(host.data());
  return image;
}

}  // namespace slamperf::testkit
