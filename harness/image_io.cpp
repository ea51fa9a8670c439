#include "image_io.h"

#include <fmt/format.h>
#include <png.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "common/error.h"
#include "input_file.h"

#ifdef SLAMPERF_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#endif

namespace slamperf {
namespace {

std::string describeLayout(int bits, int channels, bool isFloat = false) {
  return fmt::format("{}-bit{}, {} channel{}", bits, isFloat ? " float" : "", channels,
                     channels == 1 ? "" : "s");
}

// The first bytes of an image file: the PNG signature and, in a PNG, the IHDR chunk that must
// follow it (length, "IHDR", big-endian width and height).
struct ImageHeader {
  size_t bytesRead = 0;
  bool png = false;
  std::optional<uint2> size;  // from a PNG's IHDR
};

constexpr size_t kPngSignatureBytes = 8, kPngHeaderBytes = 24;

uint32_t decodeBigEndian32(const png_byte* b) {
  return uint32_t(b[0]) << 24 | uint32_t(b[1]) << 16 | uint32_t(b[2]) << 8 | uint32_t(b[3]);
}

// Reads the header and leaves `file` just after the PNG signature, where libpng expects it.
ImageHeader readImageHeader(const std::string& path, FILE* file) {
  png_byte bytes[kPngHeaderBytes] = {};
  ImageHeader header;
  header.bytesRead = std::fread(bytes, 1, sizeof bytes, file);
  if (std::ferror(file)) throw Error(fmt::format("{}: read error: {}", path, std::strerror(errno)));
  if (header.bytesRead == 0) throw Error(fmt::format("{}: empty file, not an image", path));
  header.png = header.bytesRead >= kPngSignatureBytes && png_sig_cmp(bytes, 0, kPngSignatureBytes) == 0;
  if (header.png && header.bytesRead == kPngHeaderBytes && std::memcmp(bytes + 12, "IHDR", 4) == 0) {
    header.size = uint2{decodeBigEndian32(bytes + 16), decodeBigEndian32(bytes + 20)};
  }
  if (std::fseek(file, long(kPngSignatureBytes), SEEK_SET) != 0) {
    throw Error(fmt::format("{}: cannot seek: {}", path, std::strerror(errno)));
  }
  return header;
}

// Before decoding (from the header) and after (what was decoded): the size the caller expects,
// else at most kMaxImageSide a side.
void requireSize(const std::string& path, uint2 size, std::optional<uint2> expected) {
  if (expected) {
    if (size.x > expected->x || size.y > expected->y) {
      throw Error(fmt::format("{}: image too large: {}x{} (expected {}x{})", path, size.x, size.y,
                              expected->x, expected->y));
    }
    if (size.x != expected->x || size.y != expected->y) {
      throw Error(fmt::format("{}: wrong image size: {}x{} (expected {}x{})", path, size.x, size.y,
                              expected->x, expected->y));
    }
  } else if (size.x > kMaxImageSide || size.y > kMaxImageSide) {
    throw Error(fmt::format("{}: image too large: {}x{} (each side at most {})", path, size.x, size.y,
                            kMaxImageSide));
  }
}

// ---- libpng -----------------------------------------------------------------------------------
// libpng reports errors by longjmp. The functions that call setjmp create no C++ object with a
// destructor after it, so the jump skips nothing that needs cleaning up; everything they fill is
// owned by the caller.

struct PngErrorState {
  char message[256] = "";
};

[[noreturn]] void onPngError(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngErrorState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof state->message, "%s", message);
  png_longjmp(png, 1);
}

void onPngWarning(png_structp, png_const_charp) {}  // e.g. odd colour profiles: harmless here

#ifndef SLAMPERF_HAVE_OPENCV
enum class PngTarget { depth16, colour8 };

struct DecodedPng {
  uint32_t width = 0, height = 0;
  int storedBits = 0, storedChannels = 0;  // as in the file, for messages
  bool layoutAccepted = true;              // false: the file is valid but not what was asked for
  int channels = 0;                        // of `bytes`, after libpng's transformations
  size_t rowBytes = 0;
  std::vector<uint8_t> bytes;
  std::vector<png_bytep> rows;
};

bool decodePng(FILE* file, PngTarget target, DecodedPng& out, PngErrorState& error) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, onPngError, onPngWarning);
  if (!png) {
    std::snprintf(error.message, sizeof error.message, "libpng could not allocate a reader");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(error.message, sizeof error.message, "libpng could not allocate a reader");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_init_io(png, file);
  png_set_sig_bytes(png, 8);  // the caller has read and checked the signature
  png_read_info(png, info);
  out.width = png_get_image_width(png, info);
  out.height = png_get_image_height(png, info);
  out.storedBits = png_get_bit_depth(png, info);
  out.storedChannels = png_get_channels(png, info);
  const int colourType = png_get_color_type(png, info);
  if (target == PngTarget::depth16) {
    if (out.storedBits != 16 || colourType != PNG_COLOR_TYPE_GRAY) {
      out.layoutAccepted = false;
      png_destroy_read_struct(&png, &info, nullptr);
      return true;
    }
  } else {
    // Palette and sub-byte grey expand to 8 bits (a tRNS chunk becomes an alpha channel, dropped
    // later); 16-bit keeps its high byte, as OpenCV does.
    png_set_expand(png);
    png_set_strip_16(png);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  out.channels = png_get_channels(png, info);
  out.rowBytes = png_get_rowbytes(png, info);
  out.bytes.resize(out.rowBytes * out.height);
  out.rows.resize(out.height);
  for (uint32_t y = 0; y < out.height; ++y) out.rows[y] = out.bytes.data() + y * out.rowBytes;
  png_read_image(png, out.rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

// Opens `path`, checks the PNG signature and the size in its header, and decodes it.
DecodedPng readPngFile(const std::string& path, PngTarget target, std::optional<uint2> expectedSize) {
  FilePtr file = openInputFile(path);
  const ImageHeader header = readImageHeader(path, file.get());
  if (!header.png) {
    throw Error(fmt::format(
        "{}: not a PNG file; this build reads only PNG (other image formats need OpenCV: configure with "
        "-DSLAMPERF_WITH_OPENCV=ON)",
        path));
  }
  // Without an IHDR first, libpng rejects the file before it allocates anything.
  if (header.size) requireSize(path, *header.size, expectedSize);
  DecodedPng decoded;
  PngErrorState error;
  if (!decodePng(file.get(), target, decoded, error)) {
    if (std::feof(file.get()))
      throw Error(fmt::format("{}: invalid PNG: the file ends early (truncated)", path));
    throw Error(fmt::format("{}: invalid PNG: {}", path, error.message));
  }
  return decoded;
}
#endif

bool encodePng(FILE* file, uint2 size, int bits, int colourType, png_bytep* rows, PngErrorState& error) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, onPngError, onPngWarning);
  if (!png) {
    std::snprintf(error.message, sizeof error.message, "libpng could not allocate a writer");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(error.message, sizeof error.message, "libpng could not allocate a writer");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, size.x, size.y, bits, colourType, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 3);  // renders are written during runs: favour speed over size
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

// Writes rows (already in PNG byte order) to a temporary file beside `path`, then renames it over
// `path`, so a reader never sees half an image.
void writePngAtomically(const std::string& path, uint2 size, int bits, int colourType,
                        std::vector<png_bytep>& rows) {
  static std::atomic<unsigned> counter{0};
  const std::string temporary = fmt::format("{}.tmp{}-{}", path, ::getpid(), counter++);
  std::string failure;
  {
    FilePtr file(std::fopen(temporary.c_str(), "wb"), std::fclose);
    if (!file) throw Error(fmt::format("{}: cannot open for writing: {}", temporary, std::strerror(errno)));
    PngErrorState error;
    if (!encodePng(file.get(), size, bits, colourType, rows.data(), error)) {
      failure = fmt::format("{}: PNG encoding failed: {}", path, error.message);
    } else if (std::fflush(file.get()) != 0 || std::ferror(file.get())) {
      failure = fmt::format("{}: write failed: {}", temporary, std::strerror(errno));
    }
    if (std::fclose(file.release()) != 0 && failure.empty()) {
      failure = fmt::format("{}: write failed: {}", temporary, std::strerror(errno));
    }
  }
  std::error_code ec;
  if (failure.empty()) {
    std::filesystem::rename(temporary, path, ec);
    if (ec) failure = fmt::format("{}: cannot rename {} into place: {}", path, temporary, ec.message());
  }
  if (!failure.empty()) {
    std::filesystem::remove(temporary, ec);
    throw Error(failure);
  }
}

void checkImageSize(const std::string& path, uint2 size) {
  if (size.x == 0 || size.y == 0) {
    throw Error(fmt::format("{}: cannot write an empty image ({}x{})", path, size.x, size.y));
  }
}

#ifdef SLAMPERF_HAVE_OPENCV
cv::Mat readWithOpenCv(const std::string& path, int flags, std::optional<uint2> expectedSize) {
  {
    FilePtr file = openInputFile(path);  // the system's reason if it cannot be read
    const ImageHeader header = readImageHeader(path, file.get());
    if (header.size) requireSize(path, *header.size, expectedSize);
  }
  cv::Mat mat;
  try {
    mat = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw Error(fmt::format("{}: cannot decode image: {}", path, e.what()));
  }
  if (mat.empty()) throw Error(fmt::format("{}: cannot decode image (unknown format or corrupt file)", path));
  return mat;
}

std::string describeMat(const cv::Mat& mat) {
  const int depth = mat.depth();
  const int bits = depth == CV_8U || depth == CV_8S     ? 8
                   : depth == CV_16U || depth == CV_16S ? 16
                   : depth == CV_64F                    ? 64
                                                        : 32;
  return describeLayout(bits, mat.channels(), depth == CV_32F || depth == CV_64F);
}
#endif

}  // namespace

Image16 readDepthPng(const std::string& path, std::optional<uint2> expectedSize) {
  Image16 image;
#ifdef SLAMPERF_HAVE_OPENCV
  cv::Mat mat = readWithOpenCv(path, cv::IMREAD_UNCHANGED, expectedSize);
  if (mat.type() != CV_16UC1) {
    throw Error(
        fmt::format("{}: expected a 16-bit single-channel depth image, found {}", path, describeMat(mat)));
  }
  image.size = {unsigned(mat.cols), unsigned(mat.rows)};
  image.data.resize(size_t(mat.cols) * mat.rows);
  for (int y = 0; y < mat.rows; ++y) {
    std::memcpy(image.data.data() + size_t(y) * mat.cols, mat.ptr<uint16_t>(y), sizeof(uint16_t) * mat.cols);
  }
#else
  DecodedPng png = readPngFile(path, PngTarget::depth16, expectedSize);
  if (!png.layoutAccepted) {
    throw Error(fmt::format("{}: expected a 16-bit single-channel depth image, found {}", path,
                            describeLayout(png.storedBits, png.storedChannels)));
  }
  image.size = {png.width, png.height};
  image.data.resize(size_t(png.width) * png.height);
  for (uint32_t y = 0; y < png.height; ++y) {
    const uint8_t* row = png.rows[y];
    uint16_t* dst = image.data.data() + size_t(y) * png.width;
    for (uint32_t x = 0; x < png.width; ++x) {
      dst[x] = uint16_t(row[2 * x] << 8 | row[2 * x + 1]);  // big-endian
    }
  }
#endif
  requireSize(path, image.size, expectedSize);
  return image;
}

Image8 readColourImage(const std::string& path, std::optional<uint2> expectedSize) {
  Image8 image;
  image.channels = 3;
#ifdef SLAMPERF_HAVE_OPENCV
  cv::Mat bgr = readWithOpenCv(path, cv::IMREAD_COLOR, expectedSize);  // always 8-bit, 3 channels, BGR
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  image.size = {unsigned(rgb.cols), unsigned(rgb.rows)};
  image.data.resize(size_t(rgb.cols) * rgb.rows * 3);
  for (int y = 0; y < rgb.rows; ++y) {
    std::memcpy(image.data.data() + size_t(y) * rgb.cols * 3, rgb.ptr<uint8_t>(y), size_t(rgb.cols) * 3);
  }
#else
  DecodedPng png = readPngFile(path, PngTarget::colour8, expectedSize);
  if (png.channels < 1 || png.channels > 4 || png.rowBytes != size_t(png.width) * png.channels) {
    throw Error(fmt::format("{}: unsupported PNG layout ({})", path,
                            describeLayout(png.storedBits, png.storedChannels)));
  }
  image.size = {png.width, png.height};
  image.data.resize(size_t(png.width) * png.height * 3);
  const bool grey = png.channels <= 2;  // grey or grey + alpha
  for (uint32_t y = 0; y < png.height; ++y) {
    const uint8_t* src = png.rows[y];
    uint8_t* dst = image.data.data() + size_t(y) * png.width * 3;
    for (uint32_t x = 0; x < png.width; ++x, src += png.channels, dst += 3) {
      dst[0] = src[0];
      dst[1] = grey ? src[0] : src[1];
      dst[2] = grey ? src[0] : src[2];
    }
  }
#endif
  requireSize(path, image.size, expectedSize);
  return image;
}

void writePng(const std::string& path, const uint8_t* pixels, uint2 size, int channels) {
  checkImageSize(path, size);
  int colourType = 0;
  switch (channels) {
    case 1:
      colourType = PNG_COLOR_TYPE_GRAY;
      break;
    case 3:
      colourType = PNG_COLOR_TYPE_RGB;
      break;
    case 4:
      colourType = PNG_COLOR_TYPE_RGB_ALPHA;
      break;
    default:
      throw Error(fmt::format("{}: cannot write a PNG of {} channels (1, 3 or 4)", path, channels));
  }
  std::vector<png_bytep> rows(size.y);
  const size_t rowBytes = size_t(size.x) * channels;
  // libpng takes non-const row pointers but only reads them when writing.
  for (unsigned y = 0; y < size.y; ++y) rows[y] = const_cast<png_bytep>(pixels + y * rowBytes);
  writePngAtomically(path, size, 8, colourType, rows);
}

void writeDepthPng(const std::string& path, const uint16_t* pixels, uint2 size) {
  checkImageSize(path, size);
  std::vector<uint8_t> bigEndian(size_t(size.x) * size.y * 2);
  for (size_t i = 0; i < size_t(size.x) * size.y; ++i) {
    bigEndian[2 * i] = uint8_t(pixels[i] >> 8);
    bigEndian[2 * i + 1] = uint8_t(pixels[i] & 0xff);
  }
  std::vector<png_bytep> rows(size.y);
  for (unsigned y = 0; y < size.y; ++y) rows[y] = bigEndian.data() + size_t(y) * size.x * 2;
  writePngAtomically(path, size, 16, PNG_COLOR_TYPE_GRAY, rows);
}

}  // namespace slamperf
