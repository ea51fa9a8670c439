// Reading and writing the images datasets and renders use. Built with SLAMPERF_HAVE_OPENCV, reading
// goes through OpenCV (any format it decodes); without it, through libpng (PNG only: any other
// format is an Error saying that OpenCV is needed). Writing always uses libpng, which every build
// has, so both builds write identical files.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/types.h"

namespace slamperf {

// 8-bit image, rows top to bottom, channels interleaved (RGB order when channels == 3).
struct Image8 {
  uint2 size{0, 0};
  int channels = 0;
  std::vector<uint8_t> data;  // size.x * size.y * channels
};

// 16-bit single-channel image (depth), rows top to bottom, host byte order.
struct Image16 {
  uint2 size{0, 0};
  std::vector<uint16_t> data;  // size.x * size.y
};

// The longest image side any reader accepts (datasets use it too, so every input has one cap).
constexpr uint32_t kMaxImageSide = 8192;

// Reads a 16-bit single-channel image as stored (no scaling). Anything else (8-bit, colour, alpha)
// is an Error naming the file and what it holds, e.g. "d.png: expected a 16-bit single-channel
// depth image, found 8-bit, 3 channels". A missing, unreadable or undecodable file is an Error
// with the reason, e.g. "d.png: cannot open for reading: Permission denied".
//
// The image must have `expectedSize` when given, else each side at most kMaxImageSide. A PNG's
// size is checked against its header before any pixel memory is allocated, so a corrupt header
// cannot make the reader allocate gigabytes: "d.png: image too large: 40000x40000 (expected
// 640x480)", "d.png: wrong image size: 320x240 (expected 640x480)". (Other formats, read through
// OpenCV, are checked once decoded; OpenCV caps their size itself.)
Image16 readDepthPng(const std::string& path, std::optional<uint2> expectedSize = std::nullopt);

// Reads an image as 8-bit RGB (channels == 3): grey is replicated, alpha dropped, 16-bit reduced
// to its high byte, OpenCV's BGR reordered. Errors and sizes as readDepthPng.
Image8 readColourImage(const std::string& path, std::optional<uint2> expectedSize = std::nullopt);

// Writes 8-bit PNG of 1 (grey), 3 (RGB) or 4 (RGBA) channels, tightly packed rows. Atomic: the
// file is written next to `path` under a temporary name, then renamed over it.
void writePng(const std::string& path, const uint8_t* pixels, uint2 size, int channels);

// Writes a 16-bit grey PNG (e.g. depth in TUM's 1/5000 m units or in mm), atomically.
void writeDepthPng(const std::string& path, const uint16_t* pixels, uint2 size);

}  // namespace slamperf
