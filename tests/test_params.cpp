// Parameters as data: ParamSet parsing and validation (every error names its key), the type
// descriptions users see, and kfusion::fromParams mapping every key into its struct.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/params.h"
#include "kfusion/params.h"
#include "registry.h"

namespace slamperf {
namespace {

ParamSet kfusionParams() {
  std::vector<ParamSpec> specs = kfusion::paramSpecs();
  for (const ParamSpec& s : backendParamSpecs("kfusion")) specs.push_back(s);
  return ParamSet(specs);
}

// One parameter of every type, for the parts the kfusion set does not use (booleans, free-length lists).
std::vector<ParamSpec> everyType() {
  using T = ParamType;
  return {
      {"count", T::integer, "3", 1, 8, "an integer"},
      {"scale", T::real, "0.5", 0, 1, "a real"},
      {"enabled", T::boolean, "true", 0, 0, "a boolean"},
      {"mode", T::choice, "fast", 0, 0, "a choice", {"fast", "exact"}},
      {"levels", T::integers, "10,5,4", 0, 100, "integers of any length"},
      {"weights", T::reals, "0.25,0.75", 0, 1, "reals of length 2", {}, {2}},
      {"label", T::text, "", 0, 0, "any text"},
  };
}

// Expects set() to throw slamperf::Error whose message names the key (quoted) and contains `why`.
void expectRejected(ParamSet& params, const std::string& key, const std::string& text,
                    const std::string& why) {
  SCOPED_TRACE(key + " = '" + text + "'");
  try {
    params.set(key, text);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'" + key + "'"), std::string::npos) << message;
    EXPECT_NE(message.find(why), std::string::npos) << message;
  }
}

TEST(ParamSet, KFusionDefaultsParseAndAreSLAMBenchs) {
  const ParamSet params = kfusionParams();
  for (const ParamSpec& s : params.specs()) {
    EXPECT_TRUE(params.has(s.name)) << s.name;
    EXPECT_TRUE(params.isDefault(s.name)) << s.name;
  }
  const kfusion::Params k = kfusion::fromParams(params);
  EXPECT_EQ(k.computeSizeRatio, 1);
  EXPECT_EQ(k.volumeResolution.x, 256u);
  EXPECT_EQ(k.volumeResolution.y, 256u);
  EXPECT_EQ(k.volumeResolution.z, 256u);
  EXPECT_FLOAT_EQ(k.mu, 0.1f);
  EXPECT_FLOAT_EQ(k.maxWeight, 100);
  EXPECT_FLOAT_EQ(k.icpThreshold, 1e-5f);
  EXPECT_EQ(k.pyramidIterations, (std::vector<int>{10, 5, 4}));
  EXPECT_FLOAT_EQ(k.distThreshold, 0.1f);
  EXPECT_FLOAT_EQ(k.normalThreshold, 0.8f);
  EXPECT_FLOAT_EQ(k.trackMaxResidual, 2e-2f);
  EXPECT_FLOAT_EQ(k.trackMinInlierFraction, 0.15f);
  EXPECT_EQ(k.bilateralRadius, 2);
  EXPECT_FLOAT_EQ(k.bilateralSigmaPixels, 4);
  EXPECT_FLOAT_EQ(k.bilateralSigmaRange, 0.1f);
  EXPECT_FLOAT_EQ(k.nearPlane, 0.4f);
  EXPECT_FLOAT_EQ(k.farPlane, 4.0f);
  EXPECT_FALSE(k.camera.has_value());
  EXPECT_EQ(params.choice("openmp.schedule"), "dynamic");
}

TEST(ParamSet, EveryTypeParsesValidValues) {
  ParamSet params(everyType());
  params.set("count", " 7 ");
  EXPECT_EQ(params.integer("count"), 7);
  params.set("count", "1e0");  // a whole number, however written
  EXPECT_EQ(params.integer("count"), 1);
  params.set("scale", "0.125");
  EXPECT_DOUBLE_EQ(params.real("scale"), 0.125);
  params.set("scale", "1");  // ranges are inclusive
  EXPECT_DOUBLE_EQ(params.real("scale"), 1.0);
  for (const char* yes : {"true", "TRUE", "yes", "On", "1"}) {
    params.set("enabled", "false");
    params.set("enabled", yes);
    EXPECT_TRUE(params.boolean("enabled")) << yes;
    EXPECT_EQ(params.text("enabled"), "true");
  }
  for (const char* no : {"false", "No", "off", "0"}) {
    params.set("enabled", no);
    EXPECT_FALSE(params.boolean("enabled")) << no;
  }
  params.set("mode", "exact");
  EXPECT_EQ(params.choice("mode"), "exact");
  params.set("levels", "[3, 2, 1, 0]");  // YAML-style brackets are accepted
  EXPECT_EQ(params.integers("levels"), (std::vector<int>{3, 2, 1, 0}));
  EXPECT_EQ(params.text("levels"), "3,2,1,0");
  params.set("levels", "8");
  EXPECT_EQ(params.integers("levels"), (std::vector<int>{8}));
  params.set("weights", "0.5, 1");
  EXPECT_EQ(params.reals("weights"), (std::vector<double>{0.5, 1.0}));
  EXPECT_EQ(params.text("label"), "");
  params.set("label", " NVIDIA H100, 80GB ");  // commas are no list separators here
  EXPECT_EQ(params.text("label"), "NVIDIA H100, 80GB");
}

TEST(ParamSet, KFusionValidValues) {
  ParamSet params = kfusionParams();
  params.set("volume.resolution", "128,64,32");
  EXPECT_EQ(params.integers("volume.resolution"), (std::vector<int>{128, 64, 32}));
  params.set("volume.size", "4.5, 3, 2");
  EXPECT_EQ(params.reals("volume.size"), (std::vector<double>{4.5, 3, 2}));
  params.set("icp.iterations", "2");  // any number of levels
  EXPECT_EQ(params.integers("icp.iterations"), (std::vector<int>{2}));
  params.set("icp.normal_threshold", "-1");
  EXPECT_DOUBLE_EQ(params.real("icp.normal_threshold"), -1.0);
  params.set("openmp.schedule", "guided");
  EXPECT_EQ(params.choice("openmp.schedule"), "guided");
  EXPECT_FALSE(params.isDefault("openmp.schedule"));
}

TEST(ParamSet, UnknownKeyIsAnErrorNamingIt) {
  ParamSet params = kfusionParams();
  try {
    params.set("volume.resolutoin", "128", "configs/a.yaml:12");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'volume.resolutoin'"), std::string::npos) << message;
    EXPECT_EQ(message.rfind("configs/a.yaml:12: ", 0), 0u) << "prefixed by where: " << message;
    EXPECT_NE(message.find("volume.resolution"), std::string::npos) << "lists the known keys: " << message;
  }
  EXPECT_THROW(params.real("no.such.key"), Error);
  EXPECT_THROW(params.integers("no.such.key"), Error);
}

TEST(ParamSet, BadValuesAreErrorsNamingTheKey) {
  ParamSet params = kfusionParams();
  expectRejected(params, "mu", "abc", "not a number");
  expectRejected(params, "mu", "", "not a number");
  expectRejected(params, "mu", "0.1x", "not a number");
  expectRejected(params, "mu", "nan", "not a number");
  expectRejected(params, "mu", "inf", "not a number");
  expectRejected(params, "mu", "0.1,0.2", "a single value");
  expectRejected(params, "compute_size_ratio", "1.5", "not a whole number");
  expectRejected(params, "volume.resolution", "128,64.5,32", "not a whole number");
  expectRejected(params, "icp.iterations", "10,,4", "not a number");
  expectRejected(params, "openmp.schedule", "fastest", "not a valid choice");
  expectRejected(params, "cuda.integrate", "full", "not a valid choice");

  ParamSet types(everyType());
  expectRejected(types, "enabled", "maybe", "not a boolean");
  expectRejected(types, "enabled", "2", "not a boolean");
}

TEST(ParamSet, OutOfRangeIsAnErrorNamingTheKey) {
  ParamSet params = kfusionParams();
  expectRejected(params, "mu", "2", "out of range");
  expectRejected(params, "mu", "0.0009", "out of range");
  expectRejected(params, "compute_size_ratio", "0", "out of range");
  expectRejected(params, "compute_size_ratio", "9", "out of range");
  expectRejected(params, "volume.resolution", "4", "out of range");
  expectRejected(params, "volume.resolution", "128,2048,128", "out of range");
  expectRejected(params, "icp.iterations", "10,5,101", "out of range");
  expectRejected(params, "icp.normal_threshold", "-1.01", "out of range");
  // The message says what is expected.
  try {
    params.set("compute_size_ratio", "9");
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("integer in [1, 8]"), std::string::npos) << e.what();
  }
}

TEST(ParamSet, WrongListLengthIsAnErrorNamingTheKey) {
  ParamSet params = kfusionParams();
  expectRejected(params, "volume.resolution", "128,128", "2 values given");
  expectRejected(params, "volume.size", "1,2,3,4", "4 values given");
  expectRejected(params, "camera", "500,500,320", "3 values given");
  expectRejected(params, "camera", "500", "1 values given");  // no broadcast where 0 or 4 are allowed
  ParamSet types(everyType());
  expectRejected(types, "weights", "0.1,0.2,0.3", "3 values given");
}

// params.h: "lengths (empty: any length >= 1)": icp.iterations = "" (no pyramid levels) must fail
// here, naming the key, not later in the Pipeline's constructor.
TEST(ParamSet, EmptyListIsRejectedWhereAnyLengthIsAllowed) {
  ParamSet params = kfusionParams();
  expectRejected(params, "icp.iterations", "", "");
  expectRejected(params, "icp.iterations", "[]", "");
  ParamSet types(everyType());
  expectRejected(types, "levels", "", "");
}

TEST(ParamSet, RejectedValueLeavesThePreviousOne) {
  ParamSet params = kfusionParams();
  params.set("mu", "0.05");
  EXPECT_THROW(params.set("mu", "5"), Error);
  EXPECT_DOUBLE_EQ(params.real("mu"), 0.05);
  params.set("volume.resolution", "64");
  EXPECT_THROW(params.set("volume.resolution", "64,64"), Error);
  EXPECT_EQ(params.integers("volume.resolution"), (std::vector<int>{64, 64, 64}));
}

TEST(ParamSet, SingleValueBroadcastsToVolumeResolution) {
  ParamSet params = kfusionParams();
  params.set("volume.resolution", "128");
  EXPECT_EQ(params.integers("volume.resolution"), (std::vector<int>{128, 128, 128}));
  EXPECT_EQ(params.text("volume.resolution"), "128,128,128");
  params.set("volume.size", "[3.5]");
  EXPECT_EQ(params.reals("volume.size"), (std::vector<double>{3.5, 3.5, 3.5}));
  // The default written as one value is the default.
  params.set("volume.resolution", "256");
  EXPECT_TRUE(params.isDefault("volume.resolution"));
  params.set("mu", "0.10");
  EXPECT_TRUE(params.isDefault("mu"));
  EXPECT_EQ(params.text("mu"), "0.1");
}

TEST(ParamSet, CameraMayBeEmptyOrFourNumbers) {
  ParamSet params = kfusionParams();
  EXPECT_TRUE(params.reals("camera").empty());
  EXPECT_EQ(params.text("camera"), "");
  params.set("camera", "525, 525, 319.5, 239.5");
  EXPECT_EQ(params.reals("camera"), (std::vector<double>{525, 525, 319.5, 239.5}));
  const kfusion::Params k = kfusion::fromParams(params);
  ASSERT_TRUE(k.camera.has_value());
  EXPECT_FLOAT_EQ(k.camera->fx, 525);
  EXPECT_FLOAT_EQ(k.camera->cy, 239.5f);
  for (const char* empty : {"", "[]", "  "}) {
    params.set("camera", empty);
    EXPECT_TRUE(params.reals("camera").empty()) << "'" << empty << "'";
    EXPECT_FALSE(kfusion::fromParams(params).camera.has_value());
    EXPECT_TRUE(params.isDefault("camera"));
  }
}

TEST(ParamSet, TypeNames) {
  const std::vector<ParamSpec> specs = kfusion::paramSpecs();
  auto spec = [&](const std::string& name) {
    for (const ParamSpec& s : specs)
      if (s.name == name) return s;
    ADD_FAILURE() << "no spec " << name;
    return ParamSpec{};
  };
  EXPECT_EQ(typeName(spec("compute_size_ratio")), "integer in [1, 8]");
  EXPECT_EQ(typeName(spec("mu")), "number in [0.001, 1]");
  EXPECT_EQ(typeName(spec("volume.resolution")), "3 integers in [8, 1024]");
  EXPECT_EQ(typeName(spec("volume.size")), "3 numbers in [0.1, 50]");
  EXPECT_EQ(typeName(spec("camera")), "0 or 4 numbers in [-100000, 100000]");
  EXPECT_EQ(typeName(spec("icp.iterations")), "list of integers in [0, 100]");
  const std::vector<ParamSpec> types = everyType();
  EXPECT_EQ(typeName(types[2]), "true or false");
  EXPECT_EQ(typeName(types[3]), "one of fast, exact");
  EXPECT_EQ(typeName(types[6]), "text");
  for (const ParamSpec& s : backendParamSpecs("kfusion")) {
    if (s.name == "openmp.schedule") {
      EXPECT_EQ(typeName(s), "one of static, dynamic, guided");
    }
  }
}

TEST(ParamSet, EverySpecIsDescribedAndItsDefaultIsInRange) {
  std::vector<ParamSpec> specs = kfusion::paramSpecs();
  for (const ParamSpec& s : backendParamSpecs("kfusion")) specs.push_back(s);
  for (const ParamSpec& s : specs) {
    EXPECT_FALSE(s.description.empty()) << s.name;
    EXPECT_NO_THROW(ParamSet({s})) << s.name;  // the constructor validates the default
    if (s.type != ParamType::boolean && s.type != ParamType::choice) {
      EXPECT_LE(s.min, s.max) << s.name;
    }
  }
}

TEST(KFusionParams, FromParamsMapsEveryField) {
  ParamSet params = kfusionParams();
  const std::vector<std::pair<std::string, std::string>> values = {
      {"compute_size_ratio", "2"},
      {"volume.resolution", "128,96,64"},
      {"volume.size", "4,3,2.5"},
      {"initial_position", "0.25,0.75,-0.5"},
      {"mu", "0.075"},
      {"max_weight", "50"},
      {"icp.threshold", "1e-4"},
      {"icp.iterations", "6,3"},
      {"icp.dist_threshold", "0.2"},
      {"icp.normal_threshold", "0.7"},
      {"track.max_residual", "0.03"},
      {"track.min_inliers", "0.25"},
      {"tracking_rate", "2"},
      {"integration_rate", "3"},
      {"rendering_rate", "5"},
      {"bilateral.radius", "3"},
      {"bilateral.sigma_pixels", "2.5"},
      {"bilateral.sigma_range", "0.05"},
      {"near_plane", "0.3"},
      {"far_plane", "6"},
      {"camera", "300,310,160,120"},
  };
  for (const auto& [key, text] : values) {
    params.set(key, text);
    EXPECT_FALSE(params.isDefault(key)) << key << ": pick a value that is not the default";
  }
  // Every kfusion key is covered above.
  for (const ParamSpec& s : kfusion::paramSpecs()) {
    bool covered = false;
    for (const auto& v : values) covered = covered || v.first == s.name;
    EXPECT_TRUE(covered) << s.name << " is not checked by this test";
  }
  const kfusion::Params k = kfusion::fromParams(params);
  EXPECT_EQ(k.computeSizeRatio, 2);
  EXPECT_EQ(k.volumeResolution.x, 128u);
  EXPECT_EQ(k.volumeResolution.y, 96u);
  EXPECT_EQ(k.volumeResolution.z, 64u);
  EXPECT_FLOAT_EQ(k.volumeSize.x, 4);
  EXPECT_FLOAT_EQ(k.volumeSize.y, 3);
  EXPECT_FLOAT_EQ(k.volumeSize.z, 2.5f);
  EXPECT_FLOAT_EQ(k.initialPositionFactor.x, 0.25f);
  EXPECT_FLOAT_EQ(k.initialPositionFactor.y, 0.75f);
  EXPECT_FLOAT_EQ(k.initialPositionFactor.z, -0.5f);
  EXPECT_FLOAT_EQ(k.mu, 0.075f);
  EXPECT_FLOAT_EQ(k.maxWeight, 50);
  EXPECT_FLOAT_EQ(k.icpThreshold, 1e-4f);
  EXPECT_EQ(k.pyramidIterations, (std::vector<int>{6, 3}));
  EXPECT_FLOAT_EQ(k.distThreshold, 0.2f);
  EXPECT_FLOAT_EQ(k.normalThreshold, 0.7f);
  EXPECT_FLOAT_EQ(k.trackMaxResidual, 0.03f);
  EXPECT_FLOAT_EQ(k.trackMinInlierFraction, 0.25f);
  EXPECT_EQ(k.trackingRate, 2);
  EXPECT_EQ(k.integrationRate, 3);
  EXPECT_EQ(k.renderingRate, 5);
  EXPECT_EQ(k.bilateralRadius, 3);
  EXPECT_FLOAT_EQ(k.bilateralSigmaPixels, 2.5f);
  EXPECT_FLOAT_EQ(k.bilateralSigmaRange, 0.05f);
  EXPECT_FLOAT_EQ(k.nearPlane, 0.3f);
  EXPECT_FLOAT_EQ(k.farPlane, 6);
  ASSERT_TRUE(k.camera.has_value());
  EXPECT_FLOAT_EQ(k.camera->fx, 300);
  EXPECT_FLOAT_EQ(k.camera->fy, 310);
  EXPECT_FLOAT_EQ(k.camera->cx, 160);
  EXPECT_FLOAT_EQ(k.camera->cy, 120);
}

TEST(KFusionParams, GaussianTapsAreTheSpatialGaussian) {
  const std::vector<float> taps = kfusion::gaussianTaps(2, 4.0f);
  ASSERT_EQ(taps.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(taps[i], std::exp(-(i - 2) * (i - 2) / 32.0), 1e-7) << "tap " << i;
  EXPECT_EQ(kfusion::gaussianTaps(0, 1.0f), (std::vector<float>{1.0f}));
}

TEST(Registry, BackendsAreListedAndUnknownOnesExplained) {
  const std::vector<BackendStatus> backends = listBackends();
  ASSERT_FALSE(backends.empty());
  EXPECT_EQ(backends.back().name, "cpp");
  EXPECT_TRUE(backends.back().available);
  for (const BackendStatus& b : backends) EXPECT_FALSE(b.detail.empty()) << b.name;
  const ParamSet params = kfusionParams();
  try {
    makeSetKernels("kfusion", "vulkan", params);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'vulkan'"), std::string::npos) << e.what();
  }
  for (const BackendStatus& b : backends)
    if (!b.available) {
      try {
        makeSetKernels("kfusion", b.name, params);
        ADD_FAILURE() << b.name << " accepted";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(b.detail), std::string::npos) << e.what();
      }
    }
}

}  // namespace
}  // namespace slamperf
