// The OpenCL backend's own behaviour: device selection and its errors, the embedded sources and
// the development folder that replaces them, build logs, profiling-event timing, and KinectFusion
// end to end against the cpp backend. (Kernel-by-kernel equality with cpp is
// test_kfusion_kernels.cpp's KFusionBackendTest, which runs on every available backend.)
#include <gtest/gtest.h>

#ifdef SLAMPERF_HAVE_OPENCL

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "datasets/dataset.h"
#include "kfusion/kernels.h"
#include "kfusion/params.h"
#include "kfusion_sequence.h"
#include "metrics.h"
#include "opencl/dnaslam.h"
#include "opencl/kfusion.h"
#include "opencl/runtime.h"
#include "device_skips.h"
#include "registry.h"

#if defined(__SANITIZE_ADDRESS__)
// LeakSanitizer's exit-time scan of dynamic TLS crashes ("Tracer caught signal 11", "DTLS ... at
// 0x2a20") once PoCL has loaded and unloaded enough kernel libraries (GCC 12's libsanitizer with
// glibc 2.36). Not scanning dynamic TLS avoids it; ASAN_OPTIONS, when set, still decide.
extern "C" const char* __asan_default_options() { return "intercept_tls_get_addr=0"; }
#endif

namespace slamperf {
namespace {

namespace fs = std::filesystem;


// The programs' sources by their embedded names, and where each lives in the source tree: a .cl
// file in backends/opencl/cl, shared math below kernels/.
const std::vector<std::string> kKFusionSources = {"common.cl", "kfusion.cl"};
const std::vector<std::string> kDnaSlamSources = {"common/portable.h", "dnaslam/math.h", "reduce.cl", "dnaslam.cl"};
const std::vector<std::string> kPfSlamSources = {"common/portable.h", "common/philox.h", "pfslam/math.h", "reduce.cl",
                                                 "pfslam.cl"};
// Every program's files, each once.
std::vector<std::string> everySource() {
  std::vector<std::string> names;
  for (const auto* program : {&kKFusionSources, &kDnaSlamSources, &kPfSlamSources})
    for (const std::string& name : *program)
      if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  return names;
}
bool isClFile(const std::string& name) { return name.size() > 3 && name.compare(name.size() - 3, 3, ".cl") == 0; }
std::string treePath(const std::string& name) {
  return std::string(SLAMPERF_SOURCE_DIR) + (isClFile(name) ? "/backends/opencl/cl/" : "/kernels/") + name;
}
const std::string kTreeKernels = std::string(SLAMPERF_SOURCE_DIR) + "/kernels";
const std::string kTreeCl = std::string(SLAMPERF_SOURCE_DIR) + "/backends/opencl/cl";

// A fresh folder holding the embedded sources, with `edit` applied to kfusion.cl's text.
std::string sourceCopy(const std::string& tag, const std::function<void(std::string&)>& edit) {
  const fs::path folder = fs::temp_directory_path() / fmt::format("slamperf-opencl-{}-{}", tag, getpid());
  fs::create_directories(folder);
  unsetenv("SLAMPERF_OPENCL_SOURCES");
  std::string origin;
  for (opencl::SourceFile file : opencl::programSources({"common.cl", "kfusion.cl"}, origin)) {
    if (file.name == "kfusion.cl") edit(file.text);
    std::ofstream(folder / file.name, std::ios::binary) << file.text;
  }
  return folder.string();
}

void replaceOnce(std::string& text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << "'" << from << "' is not in the source";
  text.replace(at, from.size(), to);
}

// ---- devices ----

TEST(OpenCLDevices, DescribesEveryDevice) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const std::vector<std::string> lines = opencl::describeDevices();
  const auto& devices = opencl::enumerate().devices;
  int deviceLines = 0;
  for (const std::string& line : lines) {
    std::printf("%s\n", line.c_str());
    if (line.find("compute units") != std::string::npos &&
        line.find("GiB global memory") != std::string::npos)
      ++deviceLines;
  }
  EXPECT_EQ(deviceLines, int(devices.size()));
  EXPECT_NE(lines.front().find("platform 0"), std::string::npos);
}

TEST(OpenCLDevices, StatusNamesTheDefaultDevice) {
  const BackendStatus s = opencl::status();
  EXPECT_EQ(s.name, "opencl");
  EXPECT_EQ(s.available, testkit::haveOpenclDevice());
  if (testkit::haveOpenclDevice()) {
    EXPECT_NE(s.detail.find(opencl::selectDevice("").name), std::string::npos) << s.detail;
    EXPECT_EQ(s.gpu, opencl::selectDevice("").isGpu());
  }
}

TEST(OpenCLDevices, DefaultIsTheFirstGpuElseTheFirstDevice) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const auto& devices = opencl::enumerate().devices;
  const opencl::DeviceEntry* expected = &devices.front();
  for (const auto& d : devices)
    if (d.isGpu()) {
      expected = &d;
      break;
    }
  EXPECT_EQ(opencl::selectDevice("").index, expected->index);
  EXPECT_EQ(opencl::makeKFusionKernels("")->device().info().name, expected->name);
}

TEST(OpenCLDevices, SelectsByIndexAndByNameSubstring) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  for (const auto& d : opencl::enumerate().devices) {
    SCOPED_TRACE(d.summary());
    const auto byIndex = opencl::makeKFusionKernels(std::to_string(d.index));
    EXPECT_EQ(byIndex->device().info().name, d.name);
    EXPECT_EQ(byIndex->device().info().backend, "opencl");
    // Any part of the name, in any case, finds the first device with it.
    std::string part = d.name.substr(d.name.size() / 3, std::max<size_t>(d.name.size() / 3, 1));
    for (char& c : part) c = char(std::toupper(static_cast<unsigned char>(c)));
    const opencl::DeviceEntry& found = opencl::selectDevice(part);
    std::string names = found.name + " " + found.platformName + " " + found.platformVendor;
    for (char& c : names) c = char(std::toupper(static_cast<unsigned char>(c)));
    EXPECT_NE(names.find(part), std::string::npos) << "'" << part << "' found " << found.summary();
    EXPECT_LE(found.index, d.index) << "the first device whose names contain '" << part << "'";
  }
  // The platform's name and vendor match too (e.g. "pocl", "NVIDIA").
  const auto& first = opencl::enumerate().devices.front();
  EXPECT_EQ(opencl::selectDevice(first.platformName).platform, first.platform);
  // The registry passes the "device" parameter through.
  std::vector<ParamSpec> specs = backendParamSpecs("kfusion");
  ParamSet params(specs);
  params.set("device", std::to_string(first.index));
  EXPECT_EQ(makeKernels<kfusion::Kernels>("kfusion", "opencl", params)->device().info().name, first.name);
}

TEST(OpenCLDevices, NoMatchIsAnErrorListingTheDevicesFound) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const auto& devices = opencl::enumerate().devices;
  for (const std::string& selector : {std::string("no-such-device-42"), std::to_string(devices.size())}) {
    SCOPED_TRACE(selector);
    try {
      opencl::makeKFusionKernels(selector);
      ADD_FAILURE() << "no error";
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(selector), std::string::npos) << message;
      EXPECT_NE(message.find("found:"), std::string::npos) << message;
      for (const auto& d : devices) EXPECT_NE(message.find(d.name), std::string::npos) << message;
    }
  }
}

// Bit-equality with cpp needs IEEE division and sqrt (OpenCL's default allows 2.5 and 3 ulp)
// and no relaxed-math option; the device descriptions say which a device gets.
TEST(OpenCLDevices, BuildsWithIeeeDivideSqrtWhereOfferedAndSaysSo) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  for (const auto& d : opencl::enumerate().devices) {
    SCOPED_TRACE(d.summary());
    const std::string options = opencl::contextFor(d)->buildOptions();
    std::printf("[ DEVICE   ] %s: %s; build options '%s'\n", d.name.c_str(), d.divideSqrt().c_str(),
                options.c_str());
    EXPECT_EQ(options.find("-cl-fp32-correctly-rounded-divide-sqrt") != std::string::npos,
              d.correctlyRoundedDivideSqrt)
        << options;
    for (const char* relaxed : {"-cl-mad-enable", "-cl-fast-relaxed-math", "-cl-unsafe-math-optimizations",
                                "-cl-denorms-are-zero", "-cl-finite-math-only", "-cl-no-signed-zeros"})
      EXPECT_EQ(options.find(relaxed), std::string::npos) << options;
    EXPECT_NE(d.summary().find(d.divideSqrt()), std::string::npos);
    const std::string description =
        opencl::makeKFusionKernels(std::to_string(d.index))->device().info().description;
    EXPECT_NE(description.find(d.divideSqrt()), std::string::npos) << description;
  }
  const BackendStatus s = opencl::status();
  EXPECT_NE(s.detail.find(opencl::selectDevice("").divideSqrt()), std::string::npos) << s.detail;
}

// ---- sources ----

TEST(OpenCLSources, EmbeddedSourcesAreTheFilesOfTheSourceTree) {
  std::string origin;
  for (const opencl::SourceFile& file : opencl::programSources(everySource(), origin)) {
    std::ifstream in(treePath(file.name), std::ios::binary);
    ASSERT_TRUE(in) << file.name;
    const std::string onDisk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(file.text, onDisk) << file.name << " changed since the build embedded it: rebuild";
  }
  EXPECT_EQ(origin, "embedded");
}

// A .cl file's text with its comments blanked out (line breaks kept).
std::string withoutComments(const std::string& text) {
  std::string code = text;
  for (size_t i = 0; i + 1 < code.size(); ++i) {
    if (code[i] == '/' && code[i + 1] == '/') {
      for (; i < code.size() && code[i] != '\n'; ++i) code[i] = ' ';
    } else if (code[i] == '/' && code[i + 1] == '*') {
      const size_t end = std::min(code.find("*/", i + 2), code.size() - 2) + 2;
      for (; i < end; ++i)
        if (code[i] != '\n') code[i] = ' ';
      --i;
    }
  }
  return code;
}

// Contraction of a * b + c into an FMA rounds once where C++ (-ffp-contract=off) rounds twice:
// every .cl file turns it off before any code, so each stays right if the other is replaced; the
// shared headers' dialect (common/portable.h, the first file of a program that uses it) turns it
// off for OpenCL C itself.
TEST(OpenCLSources, EveryFileTurnsContractionOffFirst) {
  std::string origin;
  std::vector<std::string> clFiles;
  for (const std::string& name : everySource())
    if (isClFile(name)) clFiles.push_back(name);
  EXPECT_EQ(kDnaSlamSources.front(), "common/portable.h");
  const std::string portable = withoutComments(opencl::programSources({"common/portable.h"}, origin)[0].text);
  const size_t pragma = portable.find("#pragma OPENCL FP_CONTRACT OFF");
  EXPECT_NE(pragma, std::string::npos);
  EXPECT_LT(pragma, portable.find("#else")) << "in the OpenCL C branch";
  for (const opencl::SourceFile& file : opencl::programSources(clFiles, origin)) {
    std::istringstream code(withoutComments(file.text));
    std::string line;
    while (std::getline(code, line) && line.find_first_not_of(" \t\r") == std::string::npos) {
    }
    EXPECT_EQ(line, "#pragma OPENCL FP_CONTRACT OFF") << file.name << "'s first line of code";
  }
}

// Built-ins whose OpenCL precision is looser than C's, or that an implementation may evaluate in
// another order or with FMAs, would make results differ from cpp's on some devices. The one
// exception: pfslam.cl's estimate takes exp of the log weights, a sum that is compared within a
// tolerance anyway (tests/test_pfslam_opencl.cpp), not bit for bit.
TEST(OpenCLSources, UseNoBuiltInLooserThanC) {
  static const std::regex looser(
      R"(\b(native_\w+|half_\w+|fast_\w+|exp|exp2|exp10|expm1|log|log2|log10|log1p|pow|pown|powr|)"
      R"(rootn|rsqrt|cbrt|hypot|sin|cos|tan|sincos|asin|acos|atan|atan2|sinh|cosh|tanh|erf|erfc|tgamma|)"
      R"(lgamma|mad|fma|dot|length|distance|normalize|cross)\s*\()");
  const std::vector<std::pair<std::string, std::string>> allowed = {{"pfslam.cl", "exp("}};
  std::string origin;
  for (const opencl::SourceFile& file : opencl::programSources(everySource(), origin)) {
    const std::string code = withoutComments(file.text);
    for (auto it = std::sregex_iterator(code.begin(), code.end(), looser); it != std::sregex_iterator(); ++it) {
      const std::string call = std::regex_replace(it->str(), std::regex(R"(\s+)"), "");
      const bool exempt = std::find(allowed.begin(), allowed.end(), std::make_pair(file.name, call)) != allowed.end();
      EXPECT_TRUE(exempt) << file.name << " calls " << it->str();
    }
  }
}

TEST(OpenCLSources, FolderReplacesTheEmbeddedSources) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  // A marked copy: inliers render as grey 77 instead of 128.
  const std::string folder = sourceCopy("marked", [](std::string& text) {
    replaceOnce(text, "storeColour(out, i, 128, 128, 128)", "storeColour(out, i, 77, 77, 77)");
  });
  testkit::ScopedEnv use("SLAMPERF_OPENCL_SOURCES", folder);
  const auto kernels = opencl::makeKFusionKernels("");
  std::vector<kfusion::TrackData> rows(4);
  rows[0].result = kfusion::kTrackInlier;
  DeviceImage<kfusion::TrackData> in(kernels->device(), {4, 1});
  in.upload(rows.data());
  DeviceImage<uchar4> out(kernels->device(), {4, 1});
  kernels->renderTrack(out, in);
  EXPECT_EQ(out.download()[0].x, 77);
  fs::remove_all(folder);
}

// OpenCL C has no include path: a shared header includes nothing when compiled as OpenCL C (the
// program prepends what it needs), every #include sitting in a branch for C++ and CUDA only.
TEST(OpenCLSources, SharedHeadersIncludeNothingInOpenCL) {
  std::string origin;
  for (const opencl::SourceFile& file : opencl::programSources(everySource(), origin)) {
    if (isClFile(file.name)) continue;
    std::istringstream code(withoutComments(file.text));
    std::vector<std::string> open;  // the conditions of the #if blocks around the current line
    std::string line;
    while (std::getline(code, line)) {
      const size_t start = line.find_first_not_of(" \t");
      if (start == std::string::npos || line[start] != '#') continue;
      const std::string directive = line.substr(start, line.find_last_not_of(" \t\r") + 1 - start);
      if (directive.rfind("#if", 0) == 0) {
        open.push_back(directive);
      } else if (directive.rfind("#else", 0) == 0 && !open.empty()) {
        open.back() = "#else of " + open.back();
      } else if (directive.rfind("#endif", 0) == 0 && !open.empty()) {
        open.pop_back();
      } else if (directive.rfind("#include", 0) == 0) {
        // OpenCL C 1.0 and 1.1 define only __OPENCL_VERSION__, later ones also __OPENCL_C_VERSION__.
        const bool guarded = std::any_of(open.begin(), open.end(), [](const std::string& c) {
          return c == "#if !defined(__OPENCL_VERSION__)" || c == "#else of #if defined(__OPENCL_VERSION__)" ||
                 c == "#if !defined(__OPENCL_C_VERSION__) && !defined(__OPENCL_VERSION__)" ||
                 c == "#else of #if defined(__OPENCL_C_VERSION__) || defined(__OPENCL_VERSION__)";
        });
        EXPECT_TRUE(guarded) << file.name << ": '" << directive << "' is not inside a branch for C++ and CUDA only";
      }
    }
  }
}

// SLAMPERF_OPENCL_SOURCES lists folders; each file comes from the first that has it, so a folder
// of edited .cl files can sit before the source tree's cl/ and kernels/.
TEST(OpenCLSources, FoldersAreSearchedInOrder) {
  const fs::path folder = fs::temp_directory_path() / fmt::format("slamperf-opencl-folders-{}", getpid());
  fs::create_directories(folder);
  std::ofstream(folder / "dnaslam.cl", std::ios::binary) << "// edited\n";
  const std::string folders = folder.string() + ":" + kTreeCl + ":" + kTreeKernels;
  testkit::ScopedEnv use("SLAMPERF_OPENCL_SOURCES", folders);
  std::string origin;
  const std::vector<opencl::SourceFile> files = opencl::programSources(kDnaSlamSources, origin);
  EXPECT_EQ(origin, folders);
  ASSERT_EQ(files.size(), 4u);
  EXPECT_EQ(files[3].text, "// edited\n");
  std::ifstream math(treePath("dnaslam/math.h"), std::ios::binary);
  EXPECT_EQ(files[1].text, std::string((std::istreambuf_iterator<char>(math)), std::istreambuf_iterator<char>()));
  try {
    opencl::programSources({"nowhere.cl"}, origin);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nowhere.cl in " + folder.string() + " or " + kTreeCl + " or " + kTreeKernels),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(folder);
}

TEST(OpenCLSources, MissingFileInTheFolderIsAnError) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const fs::path empty = fs::temp_directory_path() / fmt::format("slamperf-opencl-empty-{}", getpid());
  fs::create_directories(empty);
  testkit::ScopedEnv use("SLAMPERF_OPENCL_SOURCES", empty.string());
  try {
    opencl::makeKFusionKernels("");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("common.cl"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("SLAMPERF_OPENCL_SOURCES"), std::string::npos) << e.what();
  }
  fs::remove_all(empty);
}

TEST(OpenCLSources, CompileErrorReportsTheBuildLog) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const std::string folder = sourceCopy("broken", [](std::string& text) {
    replaceOnce(text, "  const float rangeScale",
                "  undeclared_identifier_in_bilateral = 1;\n  const float rangeScale");
  });
  testkit::ScopedEnv use("SLAMPERF_OPENCL_SOURCES", folder);
  try {
    opencl::makeKFusionKernels("");
    ADD_FAILURE() << "the broken source built";
  } catch (const Error& e) {
    const std::string message = e.what();
    std::printf("%s\n", message.c_str());
    EXPECT_NE(message.find("build log"), std::string::npos) << message;
    EXPECT_NE(message.find("undeclared_identifier_in_bilateral"), std::string::npos) << message;
    EXPECT_NE(message.find(folder), std::string::npos) << "names where the sources came from: " << message;
  }
  fs::remove_all(folder);
}

// The DNA-SLAM program too: a compile error in dnaslam.cl (here taken from a folder, with the
// shared headers from the source tree) is an Error with the build log naming the file.
TEST(OpenCLSources, DnaSlamCompileErrorReportsTheBuildLog) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const fs::path folder = fs::temp_directory_path() / fmt::format("slamperf-opencl-dnabroken-{}", getpid());
  fs::create_directories(folder);
  std::ifstream in(treePath("dnaslam.cl"), std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  replaceOnce(text, "  intensity[i] = dna_intensity(rgb, i);",
              "  undeclared_identifier_in_preprocess = 1;\n  intensity[i] = dna_intensity(rgb, i);");
  std::ofstream(folder / "dnaslam.cl", std::ios::binary) << text;
  testkit::ScopedEnv use("SLAMPERF_OPENCL_SOURCES", folder.string() + ":" + kTreeCl + ":" + kTreeKernels);
  try {
    opencl::makeDnaSlamKernels("");
    ADD_FAILURE() << "the broken source built";
  } catch (const Error& e) {
    const std::string message = e.what();
    std::printf("%s\n", message.c_str());
    EXPECT_NE(message.find("build log"), std::string::npos) << message;
    EXPECT_NE(message.find("undeclared_identifier_in_preprocess"), std::string::npos) << message;
    EXPECT_NE(message.find("dnaslam.cl"), std::string::npos) << message;
  }
  fs::remove_all(folder);
}

// ---- timing ----

// Integrates a few frames into a volume under `timer`; returns the times collected.
void timedIntegration(kfusion::Kernels& kernels, KernelTimer& timer, std::vector<double>& ms,
                      std::vector<int>& calls) {
  const kfusion::VolumeGeometry g{{96, 96, 96}, {2, 2, 2}};
  kfusion::DeviceVolume volume(kernels.device(), g);
  kernels.initVolume(volume);
  const uint2 size{160, 120};
  DeviceImage<float> depth(kernels.device(), size);
  const std::vector<float> plane(size.x * size.y, 1.5f);
  depth.upload(plane.data());
  const Intrinsics k{150, 150, 79.5f, 59.5f};
  Mat4 pose = identity4();
  pose.data[0].w = pose.data[1].w = 1.0f;  // the camera at (1, 1, 0), looking along +z
  for (int i = 0; i < 3; ++i) {
    timer.begin(kfusion::kIntegrate);
    kernels.integrate(volume, depth, inverseRigid(pose), cameraMatrix(k), 0.1f, 100);
    timer.end(kfusion::kIntegrate);
  }
  timer.begin(kfusion::kSolve);  // host work: no device command
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  timer.end(kfusion::kSolve);
  timer.collect(ms, calls);
}

TEST(OpenCLTiming, EventsAndSyncTimesAreNonZero) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const auto kernels = opencl::makeKFusionKernels("");
  for (TimingMode mode : {TimingMode::events, TimingMode::sync}) {
    SCOPED_TRACE(mode == TimingMode::sync ? "sync" : "events");
    const auto timer = kernels->device().makeTimer(kfusion::kKernelCount, mode);
    std::vector<double> ms;
    std::vector<int> calls;
    timedIntegration(*kernels, *timer, ms, calls);
    ASSERT_EQ(ms.size(), size_t(kfusion::kKernelCount));
    EXPECT_GT(ms[kfusion::kIntegrate], 0.0);
    EXPECT_EQ(calls[kfusion::kIntegrate], 3);
    EXPECT_GE(ms[kfusion::kSolve], 2.0) << "a call without device work is timed on the host";
    EXPECT_EQ(calls[kfusion::kSolve], 1);
    EXPECT_EQ(ms[kfusion::kRaycast], 0.0);
    // collect() starts over.
    timer->collect(ms, calls);
    EXPECT_EQ(ms[kfusion::kIntegrate], 0.0);
    EXPECT_EQ(calls[kfusion::kIntegrate], 0);
  }
}

// ---- work-group layouts ----

template <class T>
std::vector<unsigned char> bytesOf(const DeviceImage<T>& image) {
  std::vector<unsigned char> bytes(image.buffer().bytes());
  image.buffer().read(bytes.data());
  return bytes;
}

struct ChainOutputs {
  std::vector<std::vector<unsigned char>> images;  // each kernel's output, in chain order
  kfusion::Reduction reduction;
};

// One synthetic frame through every kernel but acquire and solve: preprocessing, two
// integrations, a raycast, tracking against it and its reduction, the renders.
ChainOutputs runChain(kfusion::Kernels& k, const RgbdFrame& frame, Intrinsics camera) {
  using namespace kfusion;
  ChainOutputs out;
  Device& dev = k.device();
  const uint2 size = frame.depthSize, half{size.x / 2, size.y / 2};
  DeviceImage<uint16_t> raw(dev, size);
  DeviceImage<float> depth(dev, size), filtered(dev, size), halved(dev, half);
  DeviceImage<float3> vertex(dev, size), normal(dev, size), refVertex(dev, size), refNormal(dev, size);
  DeviceImage<TrackData> track(dev, size);
  DeviceImage<uchar4> render(dev, size);
  k.acquire(raw, frame.depthMm.data());
  k.mm2meters(depth, raw, 1);
  k.bilateralFilter(filtered, depth, gaussianTaps(2, 4.0f), 0.1f, 2);
  k.halfSample(halved, filtered, 0.3f, 1);
  k.depth2vertex(vertex, filtered, inverseCameraMatrix(camera));
  k.vertex2normal(normal, vertex);
  const VolumeGeometry g{{80, 72, 88}, {2, 2, 2}};
  DeviceVolume volume(dev, g);
  k.initVolume(volume);
  Mat4 pose = identity4();  // the camera at (1, 1, 0) in the volume, looking along +z
  pose.data[0].w = pose.data[1].w = 1.0f;
  for (int i = 0; i < 2; ++i)
    k.integrate(volume, filtered, inverseRigid(pose), cameraMatrix(camera), 0.1f, 100);
  const float3 vs = make3(g.dimension.x / g.resolution.x, g.dimension.y / g.resolution.y,
                          g.dimension.z / g.resolution.z);
  const RaycastParams p{0.4f, 4.0f, std::min(vs.x, std::min(vs.y, vs.z)), 0.075f, 0.1f};
  const Mat4 view = pose * inverseCameraMatrix(camera);
  k.raycast(refVertex, refNormal, volume, view, p);
  k.track(track, vertex, normal, refVertex, refNormal, pose, cameraMatrix(camera) * inverseRigid(pose), 0.1f,
          0.8f);
  out.reduction = k.reduce(track, size);
  for (const auto* image : {&depth, &filtered, &halved}) out.images.push_back(bytesOf(*image));
  for (const auto* image : {&vertex, &normal, &refVertex, &refNormal}) out.images.push_back(bytesOf(*image));
  out.images.push_back(bytesOf(track));
  std::vector<unsigned char> voxels(volume.buffer().bytes());
  volume.buffer().read(voxels.data());
  out.images.push_back(voxels);
  k.renderDepth(render, depth, 0.4f, 4.0f);
  out.images.push_back(bytesOf(render));
  k.renderTrack(render, track);
  out.images.push_back(bytesOf(render));
  k.renderVolume(render, volume, view, p, make3(1, 1, 0), make3(0.1f));
  out.images.push_back(bytesOf(render));
  return out;
}

// Both work-group layouts (CPU: rows, pixel strips, voxel rows; GPU: tiles, voxel columns) give
// the cpp backend's bits on PoCL, so the GPU layout is checked before it reaches a GPU.
TEST(OpenCLLayouts, CpuAndGpuLayoutsMatchCpp) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const auto dataset = openRgbdDataset("synthetic:room,noise=kinect,frames=1,width=320,height=240");
  RgbdFrame frame;
  ASSERT_TRUE(dataset->next(frame));
  const Intrinsics camera = *dataset->intrinsics();
  std::vector<ParamSpec> specs = backendParamSpecs("kfusion");
  const ChainOutputs expected = runChain(*makeKernels<kfusion::Kernels>("kfusion", "cpp", ParamSet(specs)), frame, camera);
  const char* names[] = {"depth",     "filtered", "halved",      "vertex",      "normal",
                         "refVertex", "refNormal", "track",      "volume",      "renderDepth",
                         "renderTrack", "renderVolume"};
  for (const char* layout : {"cpu", "gpu"}) {
    SCOPED_TRACE(std::string("layout ") + layout);
    testkit::ScopedEnv use("SLAMPERF_OPENCL_LAYOUT", layout);
    const ChainOutputs actual = runChain(*opencl::makeKFusionKernels(""), frame, camera);
    ASSERT_EQ(actual.images.size(), expected.images.size());
    for (size_t i = 0; i < expected.images.size(); ++i)
      EXPECT_TRUE(actual.images[i] == expected.images[i]) << names[i] << " differs from cpp";
    for (int i = 0; i < kfusion::kReductionSize; ++i)
      EXPECT_NEAR(actual.reduction[i], expected.reduction[i],
                  i >= 28 ? 0.0 : 1e-5 * std::max(std::abs(double(expected.reduction[i])), 1.0))
          << "reduction entry " << i;
    // reduceRows sums in kfusion_host.h reduceRow's order (float chunks of 64 pixels, double
    // rows, rows in order), so on CPU devices whole runs follow cpp's trajectory to the bit.
    if (std::string(layout) == "cpu") {
      EXPECT_TRUE(actual.reduction == expected.reduction) << "the CPU layout's reduction differs from cpp's bits";
    }
  }
  EXPECT_GT(expected.reduction[28], 0.3f * frame.depthSize.x * frame.depthSize.y) << "a meaningful frame";
}

TEST(OpenCLLayouts, UnknownLayoutIsAnError) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  testkit::ScopedEnv use("SLAMPERF_OPENCL_LAYOUT", "fast");
  EXPECT_THROW(opencl::makeKFusionKernels(""), Error);
}

// ---- end to end ----

// Half resolution and a 128^3 volume keep both runs (cpp is serial) within a minute on two cores.
const kfusiontest::Overrides kHalfResolutionSmallVolume = {{"compute_size_ratio", "2"},
                                                           {"volume.resolution", "128"}};

TEST(OpenCLPipeline, SyntheticRoomTracksEveryFrameAsCppDoes) {
  SKIP_WITHOUT_OPENCL_DEVICE();
  const size_t frames = 100;
  const std::string room = fmt::format("synthetic:room,noise=kinect,frames={}", frames);
  const kfusiontest::SequenceResult cpp = kfusiontest::runSequence("cpp", room, kHalfResolutionSmallVolume);
  const kfusiontest::SequenceResult ocl =
      kfusiontest::runSequence("opencl", room, kHalfResolutionSmallVolume);
  const AteResult cppAte = absoluteTrajectoryError(cpp.groundTruth, cpp.estimate);
  const AteResult oclAte = absoluteTrajectoryError(ocl.groundTruth, ocl.estimate);
  std::printf("[ RESULT   ] cpp: %zu/%zu tracked, ATE rmse %.6f m, %.1f ms/frame\n", cpp.tracked, cpp.frames,
              cppAte.translation.rmse, cpp.msPerFrame);
  std::printf("[ RESULT   ] opencl: %zu/%zu tracked, ATE rmse %.6f m, %.1f ms/frame\n", ocl.tracked,
              ocl.frames, oclAte.translation.rmse, ocl.msPerFrame);
  EXPECT_EQ(cpp.frames, frames);
  EXPECT_EQ(ocl.frames, frames);
  EXPECT_EQ(cpp.tracked, frames);
  EXPECT_EQ(ocl.tracked, frames);
  EXPECT_NEAR(oclAte.translation.rmse, cppAte.translation.rmse, 0.001);
  EXPECT_LT(oclAte.translation.rmse, 0.02) << "a sane trajectory";
}

}  // namespace
}  // namespace slamperf

#endif  // SLAMPERF_HAVE_OPENCL
