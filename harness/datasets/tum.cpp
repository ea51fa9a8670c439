// The TUM RGB-D layout (rgb.txt, depth.txt, groundtruth.txt) and ICL-NUIM's TUM-compatible
// release (associations.txt, *.gt.freiburg), with the options undistort and time (dataset.h). The
// lists are read when the dataset opens; images are read one frame at a time in next(). A folder
// without rgb.txt is read as depth only (frames have no colour), so depth-only copies of a
// sequence work too.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <string_view>

#include "common/error.h"
#include "datasets/dataset.h"
#include "datasets/list_file.h"
#include "image_io.h"
#include "input_file.h"

namespace slamperf {
namespace {

namespace fs = std::filesystem;

constexpr double kMaxTimeDifference = 0.02;  // s, as TUM's associate.py

// ---- options --------------------------------------------------------------------------------------

enum class FrameTime { depth, colour };  // which image's timestamp stamps a frame

struct TumOptions {
  bool undistort = false;
  FrameTime time = FrameTime::depth;
};

constexpr const char* kValidKeys = "undistort (yes|no), time (depth|colour)";  // tumOptionKeys' too

// "<dir>[,key=value...]": the options, and the directory in `directory`.
TumOptions parseOptions(const std::string& spec, std::string& directory) {
  TumOptions options;
  for (const DatasetOption& option : splitTrailingOptions(spec, directory)) {
    const std::string& value = option.value;
    if (option.key == "undistort") {
      if (value != "yes" && value != "no")
        throw Error(fmt::format("tum:{}: unknown undistort '{}'; valid: yes, no", spec, value));
      options.undistort = value == "yes";
    } else if (option.key == "time") {
      if (value != "depth" && value != "colour")
        throw Error(fmt::format("tum:{}: unknown time '{}'; valid: depth, colour", spec, value));
      options.time = value == "colour" ? FrameTime::colour : FrameTime::depth;
    } else {
      throw Error(fmt::format("tum:{}: unknown option '{}'; valid keys: {}", spec, option.key, kValidKeys));
    }
  }
  if (directory.empty()) throw Error(fmt::format("tum:{}: names no directory before its options", spec));
  return options;
}

// ---- lists ----------------------------------------------------------------------------------------

// Where an image was listed, for error messages.
struct ListedImage {
  std::string path;  // as joined with the dataset directory
  std::string listFile;
  size_t line = 0;
  std::string where() const { return fmt::format("{}:{}", listFile, line); }
};

// Reads a listed image with `read`; its errors name the list and line too:
// "<dir>/depth.txt:5: <dir>/depth/1.png: image too large: ...".
template <class Read>
auto readListedImage(const ListedImage& image, Read read) -> decltype(read()) {
  try {
    return read();
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", image.where(), e.what()));
  }
}

struct FrameEntry {
  double time = 0;
  ListedImage depth, rgb;
  bool hasGroundTruth = false;
  Eigen::Isometry3d groundTruth = Eigen::Isometry3d::Identity();
};

struct TimedImage {
  double time;
  ListedImage image;
};

// rgb.txt / depth.txt: `timestamp filename`, in time order.
std::vector<TimedImage> readImageList(const fs::path& directory, const std::string& file) {
  std::vector<TimedImage> list;
  TimeOrder order(file);
  forEachDataLine(file, [&](const std::vector<std::string_view>& fields, size_t line) {
    double time = 0;
    if (fields.size() != 2 || !parseNumber(fields[0], time)) {
      throw malformedLine(file, line, "'timestamp filename'", fields);
    }
    order.check(time, fields[0], line);
    list.push_back({time, {(directory / std::string(fields[1])).string(), file, line}});
  });
  if (list.empty()) throw Error(fmt::format("{} lists no images", file));
  return list;
}

bool isUnderDepth(std::string_view path) {
  return path.rfind("depth/", 0) == 0 || path.find("/depth/") != std::string_view::npos;
}

// associations.txt: `t_depth depth/N.png t_rgb rgb/N.png` or with rgb first, in the order of the
// times that stamp the frames.
std::vector<FrameEntry> readAssociations(const fs::path& directory, const std::string& file, FrameTime stamp) {
  std::vector<FrameEntry> frames;
  TimeOrder order(file);
  forEachDataLine(file, [&](const std::vector<std::string_view>& fields, size_t line) {
    double firstTime = 0, secondTime = 0;
    if (fields.size() != 4 || !parseNumber(fields[0], firstTime) || !parseNumber(fields[2], secondTime)) {
      throw malformedLine(file, line, "'timestamp depth/file timestamp rgb/file' (or rgb first)", fields);
    }
    const bool depthFirst = isUnderDepth(fields[1]), depthSecond = isUnderDepth(fields[3]);
    if (depthFirst == depthSecond) {
      throw Error(fmt::format(
          "{}:{}: cannot tell the depth image from the rgb one: {} of '{}' and '{}' is under depth/", file,
          line, depthFirst ? "each" : "neither", fields[1], fields[3]));
    }
    const size_t d = depthFirst ? 1 : 3, c = depthFirst ? 3 : 1;
    FrameEntry entry;
    const bool depthTime = stamp == FrameTime::depth;
    entry.time = depthFirst == depthTime ? firstTime : secondTime;
    order.check(entry.time, fields[depthFirst == depthTime ? 0 : 2], line);
    entry.depth = {(directory / std::string(fields[d])).string(), file, line};
    entry.rgb = {(directory / std::string(fields[c])).string(), file, line};
    frames.push_back(std::move(entry));
  });
  if (frames.empty()) throw Error(fmt::format("{} lists no images", file));
  return frames;
}

// groundtruth.txt and *.gt.freiburg are parsed by readTumTrajectory, which keeps no line numbers:
// their order is checked here first, on the first column (malformed lines are left to it).
void requireTimeOrder(const std::string& file) {
  TimeOrder order(file);
  forEachDataLine(file, [&](const std::vector<std::string_view>& fields, size_t line) {
    double time = 0;
    if (parseNumber(fields[0], time)) order.check(time, fields[0], line);
  });
}

// Index of the element of `times` (sorted) nearest to t, or npos if none is within the limit.
size_t nearestWithin(const std::vector<double>& times, double t, double limit) {
  auto after = std::lower_bound(times.begin(), times.end(), t);
  size_t best = std::string::npos;
  double bestDifference = limit;
  for (auto it : {after, after == times.begin() ? times.end() : after - 1}) {
    if (it == times.end()) continue;
    const double difference = std::abs(*it - t);
    if (difference <= bestDifference) bestDifference = difference, best = size_t(it - times.begin());
  }
  return best;
}

std::string lowercase(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The frame number N of ".../N.png", if the stem is all digits.
bool frameNumberOf(const std::string& path, long& number) {
  const std::string stem = fs::path(path).stem().string();
  if (stem.empty() || !std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  auto [ptr, ec] = std::from_chars(stem.data(), stem.data() + stem.size(), number);
  return ec == std::errc() && ptr == stem.data() + stem.size();
}

struct Camera {
  Intrinsics intrinsics{};
  LensDistortion distortion;
  std::string name;    // for the description: "TUM freiburg1", "camera.txt"
  std::string source;  // where it came from, for the console and summary.json
};

// The directory's own name, also for "seq/", "seq/." or ".".
std::string directoryName(const fs::path& directory) {
  std::error_code ec;
  fs::path path = fs::absolute(directory, ec).lexically_normal();
  if (!path.has_filename()) path = path.parent_path();
  return path.filename().string();
}

Camera cameraFor(const fs::path& directory, const std::string& freiburgGroundTruth) {
  const std::string cameraFile = (directory / "camera.txt").string();
  if (inputExists(cameraFile)) {
    const CameraFile camera = readCameraFile(cameraFile);
    return {camera.intrinsics, camera.distortion, "camera.txt", cameraFile};
  }
  // ICL-NUIM gives fy = -480 in its own (y up) convention; its TUM-format PNGs are y down.
  const Intrinsics icl{481.2f, 480.0f, 319.5f, 239.5f};
  if (!freiburgGroundTruth.empty()) {
    return {
        icl, {}, "ICL-NUIM",
        fmt::format("ICL-NUIM, as the folder holds {}", fs::path(freiburgGroundTruth).filename().string())};
  }
  const std::string folder = directoryName(directory), name = lowercase(folder);
  auto has = [&name](const char* s) { return name.find(s) != std::string::npos; };
  auto named = [&folder](Intrinsics k, LensDistortion d, const char* camera) {
    return Camera{k, d, camera, fmt::format("{}, from the folder name '{}'", camera, folder)};
  };
  // TUM's published calibration (its d0..d4 are OpenCV's k1 k2 p1 p2 k3); freiburg3's images are
  // undistorted already.
  if (has("fr1") || has("freiburg1"))
    return named({517.3f, 516.5f, 318.6f, 255.3f}, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}, "TUM freiburg1");
  if (has("fr2") || has("freiburg2"))
    return named({520.9f, 521.0f, 325.1f, 249.7f}, {0.2312, -0.7849, -0.0033, -0.0001, 0.9172}, "TUM freiburg2");
  if (has("fr3") || has("freiburg3")) return named({535.4f, 539.2f, 320.1f, 247.6f}, {}, "TUM freiburg3");
  // ICL-NUIM folders whose *.gt.freiburg was renamed to groundtruth.txt, as tools often advise.
  if (has("icl") || has("living_room") || has("office_room") || has("_frei_png"))
    return named(icl, {}, "ICL-NUIM");
  return {{525.0f, 525.0f, 319.5f, 239.5f},
          {},
          "TUM default",
          fmt::format("TUM default, as the folder name '{}' names no known camera and there is no camera.txt",
                      folder)};
}

// Listing the folder also proves it readable: a folder we may not read is an Error with the reason.
std::string findFreiburgGroundTruth(const fs::path& directory) {
  std::vector<std::string> found;
  std::error_code ec;
  fs::directory_iterator entries(directory, ec);
  if (ec) throw Error(fmt::format("tum:{}: cannot read the folder: {}", directory.string(), ec.message()));
  for (const fs::directory_entry& entry : entries) {
    const std::string name = entry.path().filename().string();
    const std::string suffix = ".gt.freiburg";
    if (name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      found.push_back(entry.path().string());
    }
  }
  std::sort(found.begin(), found.end());
  return found.empty() ? "" : found.front();
}

class TumDataset : public RgbdDataset {
 public:
  TumDataset(const std::string& spec, const std::string& directory, const TumOptions& options)
      : spec_(spec), directory_(directory), options_(options) {
    requireDirectory();
    const std::string freiburgGroundTruth = findFreiburgGroundTruth(directory_);
    const std::string associations = (directory_ / "associations.txt").string();
    if (inputExists(associations)) {
      frames_ = readAssociations(directory_, associations, options_.time);
      hasColour_ = true;
    } else {
      associateLists();
    }
    if (frames_.empty()) {
      throw Error(fmt::format("tum:{}: no frames (no depth image has an rgb image within {} s)", directory,
                              kMaxTimeDifference));
    }
    const std::string groundTruthFile = (directory_ / "groundtruth.txt").string();
    if (inputExists(groundTruthFile)) {
      attachGroundTruth(groundTruthFile);
    } else if (!freiburgGroundTruth.empty()) {
      attachFrameNumberedGroundTruth(freiburgGroundTruth);
    }
    camera_ = cameraFor(directory_, freiburgGroundTruth);
    depthSize_ = readDepth(frames_.front().depth, std::nullopt).size;
    if (options_.undistort && !camera_.distortion.isZero())
      undistort_.emplace(depthSize_, camera_.intrinsics, camera_.distortion);
  }

  std::string description() const override {
    std::string details = fmt::format("{} frames, {}x{}, {} intrinsics", frames_.size(), depthSize_.x,
                                      depthSize_.y, camera_.name);
    if (!camera_.distortion.isZero())
      details += undistort_ ? ", lens distortion corrected" : ", lens distortion not corrected";
    if (options_.time == FrameTime::colour)
      details += hasColour_ ? ", colour times" : ", depth times (no rgb.txt)";
    if (skippedDepthFrames_) details += fmt::format(", {} depth frames without rgb skipped", skippedDepthFrames_);
    if (sharedRgbSkipped_)
      details += fmt::format(", {} depth frames sharing an rgb image with a nearer one skipped", sharedRgbSkipped_);
    if (groundTruth_.empty()) details += ", no ground truth";
    return fmt::format("tum:{} ({})", spec_, details);
  }
  uint2 depthSize() const override { return depthSize_; }
  std::optional<Intrinsics> intrinsics() const override { return camera_.intrinsics; }
  std::string intrinsicsSource() const override { return camera_.source; }
  std::string distortionCorrection() const override {
    return undistort_ ? "lens distortion corrected: " + camera_.distortion.text() : "";
  }
  std::optional<size_t> frameCount() const override { return frames_.size(); }
  const Trajectory& groundTruth() const override { return groundTruth_; }

  bool next(RgbdFrame& frame) override {
    if (nextIndex_ >= frames_.size()) return false;
    const FrameEntry& entry = frames_[nextIndex_];
    frame.index = nextIndex_++;
    frame.timestamp = entry.time;
    frame.hasGroundTruth = entry.hasGroundTruth;
    frame.groundTruth = entry.groundTruth;

    Image16 depth = readDepth(entry.depth, depthSize_);
    frame.depthSize = depth.size;
    std::vector<uint16_t>& depthMm = undistort_ ? recordedDepthMm_ : frame.depthMm;
    depthMm.resize(depth.data.size());
    // TUM stores 5000 units per metre: mm = round(v / 5), in integers.
    for (size_t i = 0; i < depth.data.size(); ++i) {
      depthMm[i] = uint16_t((uint32_t(depth.data[i]) * 2 + 5) / 10);
    }
    if (undistort_) undistort_->remapDepth(recordedDepthMm_, frame.depthMm);

    frame.rgbSize = {0, 0};
    frame.rgb.clear();
    if (entry.rgb.path.empty()) return true;  // depth only
    // TUM's colour images are registered to depth: the same size.
    Image8 rgb = readListedImage(entry.rgb, [&] { return readColourImage(entry.rgb.path, depthSize_); });
    frame.rgbSize = rgb.size;
    if (undistort_)
      undistort_->remapColour(rgb.data, frame.rgb);
    else
      frame.rgb = std::move(rgb.data);
    return true;
  }

 private:
  static Image16 readDepth(const ListedImage& image, std::optional<uint2> expectedSize) {
    return readListedImage(image, [&] { return readDepthPng(image.path, expectedSize); });
  }

  void requireDirectory() const {
    std::error_code ec;
    const fs::file_status status = fs::status(directory_, ec);
    if (fs::is_directory(status)) return;
    const std::string reason = status.type() == fs::file_type::not_found ? "directory does not exist"
                               : ec                                      ? ec.message()
                                                                         : "is not a directory";
    // "tum:/d,undistort": an option without its value reads as part of the folder's name.
    const std::string hint = directory_.string().find(',') == std::string::npos
                                 ? ""
                                 : fmt::format(" (options follow it as ,key=value; valid keys: {})", kValidKeys);
    throw Error(fmt::format("tum:{}: {}{}", directory_.string(), reason, hint));
  }

  void requireListFile(const fs::path& file) const {
    if (!inputExists(file.string())) {
      throw Error(
          fmt::format("tum:{}: {} does not exist (a TUM RGB-D folder holds depth.txt (and rgb.txt), or "
                      "associations.txt)",
                      directory_.string(), file.string()));
    }
  }

  // Each depth frame with the nearest rgb frame within the limit; the rest are skipped. Stamped at
  // the colour times, two depth frames nearest to one rgb frame would share a time: the farther is
  // skipped. Without rgb.txt every depth frame is kept, without colour.
  void associateLists() {
    const fs::path rgbFile = directory_ / "rgb.txt", depthFile = directory_ / "depth.txt";
    requireListFile(depthFile);
    const std::vector<TimedImage> depth = readImageList(directory_, depthFile.string());
    if (!inputExists(rgbFile.string())) {
      for (const TimedImage& image : depth) {
        FrameEntry entry;
        entry.time = image.time;
        entry.depth = image.image;
        frames_.push_back(std::move(entry));
      }
      return;
    }
    hasColour_ = true;
    const std::vector<TimedImage> rgb = readImageList(directory_, rgbFile.string());  // in time order
    std::vector<double> rgbTimes;
    for (const TimedImage& image : rgb) rgbTimes.push_back(image.time);
    const bool colourTime = options_.time == FrameTime::colour;
    size_t previousMatch = std::string::npos;  // nearest matches follow the depth times' order
    double previousGap = 0;
    for (const TimedImage& image : depth) {
      const size_t match = nearestWithin(rgbTimes, image.time, kMaxTimeDifference);
      if (match == std::string::npos) {
        ++skippedDepthFrames_;
        continue;
      }
      FrameEntry entry;
      entry.time = colourTime ? rgb[match].time : image.time;
      entry.depth = image.image;
      entry.rgb = rgb[match].image;
      const double gap = std::abs(rgb[match].time - image.time);
      if (colourTime && match == previousMatch) {
        ++sharedRgbSkipped_;
        if (gap < previousGap) {
          frames_.back() = std::move(entry);
          previousGap = gap;
        }
        continue;
      }
      frames_.push_back(std::move(entry));
      previousMatch = match;
      previousGap = gap;
    }
  }

  void attachGroundTruth(const std::string& file) {
    requireTimeOrder(file);
    groundTruth_ = readTumTrajectory(file);
    std::vector<double> times;
    for (const StampedPose& pose : groundTruth_) times.push_back(pose.time);
    for (FrameEntry& frame : frames_) {
      const size_t match = nearestWithin(times, frame.time, kMaxTimeDifference);
      if (match == std::string::npos) continue;
      frame.hasGroundTruth = true;
      frame.groundTruth = groundTruth_[match].pose;
    }
  }

  // ICL-NUIM: the first column is the frame number N of depth/N.png (the association's timestamp
  // when the file name has no number); poses are restamped with the frames' timestamps.
  void attachFrameNumberedGroundTruth(const std::string& file) {
    requireTimeOrder(file);
    const Trajectory numbered = readTumTrajectory(file);
    std::map<long, const StampedPose*> byNumber;
    for (const StampedPose& pose : numbered) byNumber[std::lround(pose.time)] = &pose;
    for (FrameEntry& frame : frames_) {
      long number = 0;
      if (!frameNumberOf(frame.depth.path, number)) number = std::lround(frame.time);
      auto found = byNumber.find(number);
      if (found == byNumber.end()) continue;
      frame.hasGroundTruth = true;
      frame.groundTruth = found->second->pose;
      groundTruth_.push_back({frame.time, frame.groundTruth});
    }
  }

  std::string spec_;  // after "tum:"
  fs::path directory_;
  TumOptions options_;
  std::vector<FrameEntry> frames_;
  bool hasColour_ = false;  // rgb.txt or associations.txt
  Trajectory groundTruth_;
  Camera camera_{};
  uint2 depthSize_{0, 0};
  std::optional<UndistortMap> undistort_;  // with undistort=yes and a camera with distortion
  std::vector<uint16_t> recordedDepthMm_;  // a frame's depth before undistort_
  size_t nextIndex_ = 0;
  size_t skippedDepthFrames_ = 0;
  size_t sharedRgbSkipped_ = 0;  // time=colour: depth frames whose rgb frame stamps a nearer one
};

}  // namespace

std::vector<std::string> tumOptionKeys() { return {"undistort", "time"}; }

std::unique_ptr<RgbdDataset> openTumDataset(const std::string& directoryAndOptions) {
  std::string directory;
  const TumOptions options = parseOptions(directoryAndOptions, directory);
  return std::make_unique<TumDataset>(directoryAndOptions, directory, options);
}

}  // namespace slamperf
