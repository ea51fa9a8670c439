// SLAMBench's .raw: per frame uint32 w, uint32 h, w*h uint16 depth (mm), uint32 w, uint32 h,
// w*h*3 RGB bytes, little-endian. Streamed with an ifstream, one frame at a time.
#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <ostream>

#include "common/error.h"
#include "datasets/dataset.h"
#include "image_io.h"
#include "input_file.h"

namespace slamperf {
namespace {

constexpr double kRawFrameRate = 30;  // .raw has no timestamps; SLAMBench's sequences are 30 Hz

bool hostIsLittleEndian() {
  const uint16_t probe = 1;
  uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

uint32_t decodeLittleEndian32(const unsigned char* b) {
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

void swapBytes16(std::vector<uint16_t>& values) {
  for (uint16_t& v : values) v = uint16_t(v << 8 | v >> 8);
}

class RawDataset : public RgbdDataset {
 public:
  explicit RawDataset(const std::string& path) : path_(path) {
    try {
      in_ = openInputStream(path, std::ios::binary);
    } catch (const Error& e) {
      throw Error(fmt::format("raw:{}", e.what()));
    }
    std::error_code ec;
    fileSize_ = std::filesystem::file_size(path, ec);
    if (ec) throw Error(fmt::format("raw:{}: cannot read the file size: {}", path, ec.message()));
    if (fileSize_ == 0) throw Error(fmt::format("raw:{}: empty file, no frames", path));
    // The first frame's sizes fix the sizes of all frames.
    depthSize_ = readSize("depth size");
    skipBytes(depthBytes(depthSize_), "depth");
    rgbSize_ = readSize("colour size");
    const uint64_t frameBytes = 16 + depthBytes(depthSize_) + rgbBytes(rgbSize_);
    if (fileSize_ % frameBytes == 0) frameCount_ = size_t(fileSize_ / frameBytes);
    in_.clear();
    in_.seekg(0);
    offset_ = 0;
  }

  std::string description() const override {
    return fmt::format("raw:{} ({} frames, {}x{})", path_,
                       frameCount_ ? std::to_string(*frameCount_) : std::string("unknown number of"),
                       depthSize_.x, depthSize_.y);
  }
  uint2 depthSize() const override { return depthSize_; }
  std::optional<Intrinsics> intrinsics() const override { return std::nullopt; }
  std::string intrinsicsSource() const override { return ""; }
  std::optional<size_t> frameCount() const override { return frameCount_; }
  const Trajectory& groundTruth() const override { return groundTruth_; }

  bool next(RgbdFrame& frame) override {
    if (offset_ == fileSize_) return false;
    const uint2 depthSize = readSize("depth size");
    if (depthSize.x != depthSize_.x || depthSize.y != depthSize_.y) {
      throw Error(
          fmt::format("raw:{}: frame {} at byte {}: depth size {}x{} differs from the first frame's {}x{}",
                      path_, nextIndex_, offset_ - 8, depthSize.x, depthSize.y, depthSize_.x, depthSize_.y));
    }
    frame.depthSize = depthSize;
    readArray(frame.depthMm, depthBytes(depthSize), "depth");
    if (!hostIsLittleEndian()) swapBytes16(frame.depthMm);

    const uint2 rgbSize = readSize("colour size");
    if (rgbSize.x != rgbSize_.x || rgbSize.y != rgbSize_.y) {
      throw Error(
          fmt::format("raw:{}: frame {} at byte {}: colour size {}x{} differs from the first frame's {}x{}",
                      path_, nextIndex_, offset_ - 8, rgbSize.x, rgbSize.y, rgbSize_.x, rgbSize_.y));
    }
    frame.rgbSize = rgbSize;
    readArray(frame.rgb, rgbBytes(rgbSize), "colour");

    frame.index = nextIndex_++;
    frame.timestamp = double(frame.index) / kRawFrameRate;
    frame.hasGroundTruth = false;
    frame.groundTruth.setIdentity();
    return true;
  }

 private:
  static uint64_t depthBytes(uint2 size) { return uint64_t(size.x) * size.y * 2; }
  static uint64_t rgbBytes(uint2 size) { return uint64_t(size.x) * size.y * 3; }

  // A header's sizes are checked against what is left of the file before anything is allocated
  // for them, so that a corrupt header cannot ask for gigabytes.
  void requireInFile(uint64_t bytes, const char* what) const {
    if (bytes > fileSize_ - offset_) {
      throw Error(
          fmt::format("raw:{}: frame {} is truncated: {} bytes of {} expected at byte {}, the file ends at "
                      "byte {}",
                      path_, nextIndex_, bytes, what, offset_, fileSize_));
    }
  }

  void readBytes(void* destination, uint64_t bytes, const char* what) {
    requireInFile(bytes, what);
    in_.read(static_cast<char*>(destination), std::streamsize(bytes));
    if (uint64_t(in_.gcount()) != bytes) {  // the file shrank, or the disk failed
      throw Error(fmt::format("raw:{}: frame {}: reading {} bytes of {} at byte {} failed: {}", path_,
                              nextIndex_, bytes, what, offset_,
                              errno ? std::strerror(errno) : "unexpected end"));
    }
    offset_ += bytes;
  }

  template <class T>
  void readArray(std::vector<T>& values, uint64_t bytes, const char* what) {
    requireInFile(bytes, what);
    values.resize(size_t(bytes / sizeof(T)));
    readBytes(values.data(), bytes, what);
  }

  void skipBytes(uint64_t bytes, const char* what) {
    requireInFile(bytes, what);
    in_.seekg(std::streamoff(bytes), std::ios::cur);
    offset_ += bytes;
  }

  uint2 readSize(const char* what) {
    unsigned char header[8];
    readBytes(header, sizeof header, what);
    const uint2 size{decodeLittleEndian32(header), decodeLittleEndian32(header + 4)};
    if (size.x == 0 || size.y == 0 || size.x > kMaxImageSide || size.y > kMaxImageSide) {
      throw Error(
          fmt::format("raw:{}: frame {} at byte {}: {} {}x{} is not plausible (each side must be 1..{}); "
                      "is this a SLAMBench .raw file?",
                      path_, nextIndex_, offset_ - 8, what, size.x, size.y, kMaxImageSide));
    }
    return size;
  }

  std::string path_;
  std::ifstream in_;
  uint64_t fileSize_ = 0;
  uint64_t offset_ = 0;  // of the next byte to read
  uint2 depthSize_{0, 0}, rgbSize_{0, 0};
  std::optional<size_t> frameCount_;
  size_t nextIndex_ = 0;
  Trajectory groundTruth_;
};

void writeLittleEndian32(std::ostream& out, uint32_t v) {
  const char bytes[4] = {char(v & 0xff), char(v >> 8 & 0xff), char(v >> 16 & 0xff), char(v >> 24 & 0xff)};
  out.write(bytes, 4);
}

}  // namespace

std::unique_ptr<RgbdDataset> openRawDataset(const std::string& path) {
  return std::make_unique<RawDataset>(path);
}

void appendRawFrame(std::ostream& out, const RgbdFrame& frame) {
  const size_t pixels = size_t(frame.depthSize.x) * frame.depthSize.y;
  if (pixels == 0 || frame.depthMm.size() != pixels) {
    throw Error(fmt::format("appendRawFrame: frame {} has {} depth values for a {}x{} image", frame.index,
                            frame.depthMm.size(), frame.depthSize.x, frame.depthSize.y));
  }
  writeLittleEndian32(out, frame.depthSize.x);
  writeLittleEndian32(out, frame.depthSize.y);
  if (hostIsLittleEndian()) {
    out.write(reinterpret_cast<const char*>(frame.depthMm.data()), std::streamsize(pixels * 2));
  } else {
    std::vector<uint16_t> swapped = frame.depthMm;
    swapBytes16(swapped);
    out.write(reinterpret_cast<const char*>(swapped.data()), std::streamsize(pixels * 2));
  }
  if (frame.rgb.empty()) {
    writeLittleEndian32(out, frame.depthSize.x);
    writeLittleEndian32(out, frame.depthSize.y);
    const std::vector<char> black(pixels * 3, 0);
    out.write(black.data(), std::streamsize(black.size()));
  } else {
    const size_t rgbPixels = size_t(frame.rgbSize.x) * frame.rgbSize.y;
    if (frame.rgb.size() != rgbPixels * 3) {
      throw Error(fmt::format("appendRawFrame: frame {} has {} colour bytes for a {}x{} RGB image",
                              frame.index, frame.rgb.size(), frame.rgbSize.x, frame.rgbSize.y));
    }
    writeLittleEndian32(out, frame.rgbSize.x);
    writeLittleEndian32(out, frame.rgbSize.y);
    out.write(reinterpret_cast<const char*>(frame.rgb.data()), std::streamsize(frame.rgb.size()));
  }
  if (!out) throw Error(fmt::format("appendRawFrame: writing frame {} failed", frame.index));
}

}  // namespace slamperf
