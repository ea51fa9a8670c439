// The built-in procedural RGB-D scenes: analytic ray casting of a room of boxes, spheres and
// cylinders along a known trajectory, with optional Kinect-like or time-of-flight-like noise.
// The scene, trajectory and noise numbers are documented in dataset.h.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string_view>
#include <vector>

#include "common/error.h"
#include "datasets/dataset.h"

namespace slamperf {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegree = kPi / 180;
constexpr double kFrameRate = 30;
constexpr size_t kMaxFrames = 1000000;  // ground truth is kept for every frame (~136 bytes each)

// ---- scene description -------------------------------------------------------------------------

struct Material {
  Vector3d colourA, colourB;  // the two checker colours, 0..1
  double checkerSize;         // m
  double waveLength;          // m, of the gentle sinusoidal variation
};

enum class Shape { box, sphere, cylinder };

struct Primitive {
  Shape shape;
  Vector3d centre;
  // box: half extents along its local axes; sphere: (radius, -, -); cylinder: (radius, half length, -)
  Vector3d half;
  Matrix3d worldToLocal = Matrix3d::Identity();  // box only
  int axis = 1;                                  // cylinder only: 0 x, 1 y, 2 z
  int material = 0;
  double boundingRadius = 0;  // of a sphere about `centre` enclosing the shape, to skip most rays cheaply
};

// The room is a box seen from inside; its faces are indexed -x, +x, -y, +y, -z, +z.
struct Scene {
  // Floor and ceiling nearer than the side walls, so that the first camera sees both.
  Vector3d roomMin{-0.95, -0.75, -0.6};
  Vector3d roomMax{0.95, 0.65, 1.95};
  std::array<int, 6> roomFaceMaterial{};
  std::vector<Primitive> primitives;
  std::vector<Material> materials;
  Vector3d light{0, -0.7, 0.7};
};

Matrix3d rotationAboutY(double degrees) {
  return Eigen::AngleAxisd(degrees * kDegree, Vector3d::UnitY()).toRotationMatrix();
}

Primitive box(Vector3d centre, Vector3d half, double yawDegrees, int material) {
  Primitive p{Shape::box, centre, half};
  p.worldToLocal = rotationAboutY(yawDegrees).transpose();
  p.material = material;
  p.boundingRadius = half.norm();
  return p;
}

Primitive sphere(Vector3d centre, double radius, int material) {
  Primitive p{Shape::sphere, centre, Vector3d(radius, 0, 0)};
  p.material = material;
  p.boundingRadius = radius;
  return p;
}

Primitive cylinder(Vector3d centre, int axis, double radius, double halfLength, int material) {
  Primitive p{Shape::cylinder, centre, Vector3d(radius, halfLength, 0)};
  p.axis = axis;
  p.material = material;
  p.boundingRadius = std::hypot(radius, halfLength);
  return p;
}

// Walls, floor and ceiling shared by both scenes: materials 0..5 in face order.
void addRoomMaterials(Scene& scene, const Vector3d& leftWall, const Vector3d& rightWall,
                      const Vector3d& backWall) {
  scene.materials = {
      {leftWall, leftWall * 0.75, 0.20, 0.31},
      {rightWall, rightWall * 0.75, 0.18, 0.29},
      {{0.86, 0.86, 0.84}, {0.70, 0.72, 0.76}, 0.30, 0.43},  // ceiling
      {{0.58, 0.42, 0.26}, {0.36, 0.23, 0.13}, 0.25, 0.37},  // floor
      {{0.50, 0.50, 0.50}, {0.40, 0.40, 0.40}, 0.30, 0.50},  // front wall (behind the camera)
      {backWall, backWall * 0.7, 0.15, 0.27},
  };
  scene.roomFaceMaterial = {0, 1, 2, 3, 4, 5};
}

int addMaterial(Scene& scene, Vector3d a, Vector3d b, double checkerSize, double waveLength) {
  scene.materials.push_back({a, b, checkerSize, waveLength});
  return int(scene.materials.size()) - 1;
}

Scene roomScene() {
  Scene scene;
  addRoomMaterials(scene, {0.86, 0.78, 0.60}, {0.62, 0.80, 0.62}, {0.62, 0.70, 0.86});
  const int red = addMaterial(scene, {0.85, 0.25, 0.20}, {0.95, 0.75, 0.30}, 0.08, 0.21);
  const int blue = addMaterial(scene, {0.20, 0.30, 0.80}, {0.60, 0.70, 0.95}, 0.10, 0.23);
  const int yellow = addMaterial(scene, {0.90, 0.85, 0.30}, {0.30, 0.60, 0.20}, 0.07, 0.19);
  const int purple = addMaterial(scene, {0.60, 0.30, 0.70}, {0.95, 0.90, 0.95}, 0.06, 0.17);
  const int teal = addMaterial(scene, {0.15, 0.60, 0.60}, {0.90, 0.90, 0.80}, 0.09, 0.25);
  const int wood = addMaterial(scene, {0.70, 0.50, 0.30}, {0.50, 0.32, 0.18}, 0.05, 0.33);
  const int metal = addMaterial(scene, {0.75, 0.75, 0.78}, {0.45, 0.45, 0.50}, 0.12, 0.29);
  scene.primitives = {
      box({-0.50, 0.45, 1.45}, {0.20, 0.20, 0.20}, 25, red),   // crate on the floor
      box({0.55, 0.15, 1.70}, {0.15, 0.50, 0.12}, -15, blue),  // tall box by the right wall
      sphere({0.05, 0.10, 1.30}, 0.20, yellow),                // in front of the first camera
      cylinder({0.05, 0.475, 1.30}, 1, 0.06, 0.175, metal),    // ... on a pedestal
      sphere({-0.45, -0.40, 1.60}, 0.14, purple),              // hanging high on the left
      cylinder({0.45, 0.40, 1.05}, 1, 0.10, 0.25, teal),       // standing on the floor
      cylinder({-0.10, 0.55, 1.75}, 0, 0.10, 0.35, metal),     // lying along x by the back wall
      box({-0.85, -0.20, 1.10}, {0.10, 0.03, 0.25}, 0, wood),  // shelf on the left wall
      cylinder({0.60, -0.67, 1.15}, 2, 0.06, 0.75, metal),     // pipe along the ceiling
  };
  return scene;
}

Scene officeScene() {
  Scene scene;
  addRoomMaterials(scene, {0.90, 0.88, 0.80}, {0.80, 0.70, 0.62}, {0.70, 0.80, 0.70});
  const int desk = addMaterial(scene, {0.72, 0.55, 0.36}, {0.55, 0.38, 0.22}, 0.09, 0.31);
  const int steel = addMaterial(scene, {0.35, 0.35, 0.38}, {0.60, 0.60, 0.62}, 0.05, 0.20);
  const int screen = addMaterial(scene, {0.10, 0.12, 0.18}, {0.30, 0.45, 0.75}, 0.06, 0.17);
  const int lamp = addMaterial(scene, {0.98, 0.92, 0.60}, {0.85, 0.55, 0.25}, 0.05, 0.13);
  const int cabinet = addMaterial(scene, {0.40, 0.45, 0.60}, {0.75, 0.78, 0.85}, 0.11, 0.27);
  const int bin = addMaterial(scene, {0.20, 0.55, 0.30}, {0.80, 0.85, 0.40}, 0.07, 0.19);
  const int ball = addMaterial(scene, {0.90, 0.20, 0.20}, {0.95, 0.95, 0.95}, 0.06, 0.15);
  scene.primitives = {
      // A low desk (top y 0.375..0.425, low enough to be seen at less than 80 deg incidence).
      box({0.10, 0.40, 1.45}, {0.55, 0.025, 0.30}, 0, desk),
      box({0.15, 0.205, 1.65}, {0.25, 0.17, 0.02}, 10, screen),  // monitor on the desk
      sphere({-0.30, 0.275, 1.35}, 0.10, lamp),                  // lamp globe on the desk
      box({-0.70, 0.20, 1.00}, {0.15, 0.45, 0.20}, 0, cabinet),
      cylinder({0.70, 0.50, 0.90}, 1, 0.12, 0.15, bin),
      sphere({0.30, 0.50, 1.00}, 0.15, ball),
  };
  for (double x : {-0.40, 0.60}) {
    for (double z : {1.20, 1.70}) {
      scene.primitives.push_back(cylinder({x, 0.5375, z}, 1, 0.025, 0.1125, steel));  // desk legs
    }
  }
  return scene;
}

struct SceneEntry {
  const char* name;
  Scene (*build)();
};
constexpr SceneEntry kScenes[] = {{"room", roomScene}, {"office", officeScene}};

// ---- elementary functions for the batched loops ------------------------------------------------
// The renderer's hot loops run over batches of pixels under `omp simd`; libm's scalar sin, cos and
// log would keep them scalar and cost most of a frame. These are within 2 ulp of libm, which moves
// a colour byte or a depth millimetre only when its exact value lies within ~1e-13 of a rounding
// boundary. Integer rounding uses the 1.5 * 2^52 trick (exact in round-to-nearest, without
// -ffast-math) rather than std::floor / nearbyint, which are library calls without SSE4.1.

constexpr double kRoundingShift = 6755399441055744.0;  // 1.5 * 2^52

// x rounded to the nearest integer (ties to even), for |x| < 2^51.
inline double roundToInteger(double x) { return (x + kRoundingShift) - kRoundingShift; }

inline double floorSmall(double x) {
  const double r = roundToInteger(x);
  return r > x ? r - 1 : r;
}

// std::lround for 0 <= x < 2^51: ties away from zero.
inline double roundHalfUp(double x) {
  const double r = roundToInteger(x);
  return x - r == 0.5 ? r + 1 : r;
}

// pi in parts of 33, 33 and 53 bits: q * part is exact for |q| < 2^20 (Cody-Waite reduction).
constexpr double kPi1 = 3.1415926534682512, kPi2 = 1.2154201012607932e-10, kPi3 = 4.044532497591901e-21;

// sin x for |x| < 2^20: x = q pi + r, |r| <= pi / 2, sin x = (-1)^q sin r, with sin r's Taylor
// series to r^21 (truncation error below 2e-18).
inline double fastSin(double x) {
  const double q = roundToInteger(x * (1 / kPi));
  const double r = ((x - q * kPi1) - q * kPi2) - q * kPi3, r2 = r * r;
  double p = 1.0 / 51090942171709440000.0;  // 1 / 21!
  p = p * r2 - 1.0 / 121645100408832000.0;
  p = p * r2 + 1.0 / 355687428096000.0;
  p = p * r2 - 1.0 / 1307674368000.0;
  p = p * r2 + 1.0 / 6227020800.0;
  p = p * r2 - 1.0 / 39916800.0;
  p = p * r2 + 1.0 / 362880.0;
  p = p * r2 - 1.0 / 5040.0;
  p = p * r2 + 1.0 / 120.0;
  p = p * r2 - 1.0 / 6.0;
  const double s = r + r * r2 * p;
  const double half = q * 0.5;
  return roundToInteger(half) != half ? -s : s;
}

// sin x and cos x for 0 <= x < 2^20: x = j pi / 2 + r, |r| <= pi / 4, Taylor series of sin r to
// r^17 and cos r to r^18, then the quadrant j mod 4 swaps and negates them.
inline void fastSinCos(double x, double& sinX, double& cosX) {
  const double j = roundToInteger(x * (2 / kPi));
  const double r = ((x - j * (kPi1 / 2)) - j * (kPi2 / 2)) - j * (kPi3 / 2), r2 = r * r;
  double ps = 1.0 / 355687428096000.0;  // 1 / 17!
  ps = ps * r2 - 1.0 / 1307674368000.0;
  ps = ps * r2 + 1.0 / 6227020800.0;
  ps = ps * r2 - 1.0 / 39916800.0;
  ps = ps * r2 + 1.0 / 362880.0;
  ps = ps * r2 - 1.0 / 5040.0;
  ps = ps * r2 + 1.0 / 120.0;
  ps = ps * r2 - 1.0 / 6.0;
  const double s = r + r * r2 * ps;
  double pc = -1.0 / 6402373705728000.0;  // -1 / 18!
  pc = pc * r2 + 1.0 / 20922789888000.0;
  pc = pc * r2 - 1.0 / 87178291200.0;
  pc = pc * r2 + 1.0 / 479001600.0;
  pc = pc * r2 - 1.0 / 3628800.0;
  pc = pc * r2 + 1.0 / 40320.0;
  pc = pc * r2 - 1.0 / 720.0;
  pc = pc * r2 + 1.0 / 24.0;
  const double c = 1 - 0.5 * r2 + r2 * r2 * pc;
  const double quadrant = j - 4 * roundToInteger(j * 0.25 - 0.375);  // j mod 4, as 0..3
  const bool swap = quadrant == 1 || quadrant == 3;
  const double sr = swap ? c : s, cr = swap ? s : c;
  sinX = quadrant >= 2 ? -sr : sr;
  cosX = quadrant == 1 || quadrant == 2 ? -cr : cr;
}

inline double bitsToDouble(uint64_t bits) {
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

inline uint64_t doubleToBits(double d) {
  uint64_t bits;
  std::memcpy(&bits, &d, sizeof bits);
  return bits;
}

// ln x for positive normal x: x = 2^e m with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh s with
// s = (m - 1) / (m + 1), |s| < 0.172, whose odd series to s^23 is exact to 1e-18. The exponent
// becomes a double through the low bits of 2^52 + e, avoiding int64 conversions that SIMD lacks.
inline double fastLog(double x) {
  const uint64_t bits = doubleToBits(x);
  double e = bitsToDouble((bits >> 52) | 0x4330000000000000ull) - (4503599627370496.0 + 1023);
  double m = bitsToDouble((bits & 0x000FFFFFFFFFFFFFull) | 0x3FF0000000000000ull);
  const bool high = m > 1.4142135623730951;
  m = high ? m * 0.5 : m;
  e = high ? e + 1 : e;
  const double s = (m - 1) / (m + 1), s2 = s * s;
  double p = 1.0 / 23;
  p = p * s2 + 1.0 / 21;
  p = p * s2 + 1.0 / 19;
  p = p * s2 + 1.0 / 17;
  p = p * s2 + 1.0 / 15;
  p = p * s2 + 1.0 / 13;
  p = p * s2 + 1.0 / 11;
  p = p * s2 + 1.0 / 9;
  p = p * s2 + 1.0 / 7;
  p = p * s2 + 1.0 / 5;
  p = p * s2 + 1.0 / 3;
  const double lnM = 2 * s + 2 * s * s2 * p;
  constexpr double kLn2Hi = 0.6931471805592082, kLn2Lo = 7.371002565167799e-13;  // e * kLn2Hi is exact
  return e * kLn2Hi + (lnM + e * kLn2Lo);
}

// ---- ray casting -------------------------------------------------------------------------------
// Rays are o + t d with d = R (a, b, 1): t is then the hit's z in the camera frame, i.e. its depth.
// A tile of rays is cast together, held as arrays, one primitive at a time over the whole batch so
// that the loops vectorise (no early exits: a lane that misses just keeps its hit). Per frame, what
// depends only on the camera origin is computed once per primitive, and each tile tests only the
// primitives whose bounding spheres its rays can reach.

constexpr unsigned kTile = 16;  // pixels square: the unit of culling and of batching
constexpr int kBatch = kTile * kTile;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// A batch of rays and, once cast, their nearest hits.
struct RayBatch {
  int count = 0;
  double dx[kBatch], dy[kBatch], dz[kBatch];  // direction
  double dd[kBatch];                          // |d|^2
  double t[kBatch];                           // the nearest hit's t, i.e. depth
  double nx[kBatch], ny[kBatch], nz[kBatch];  // its unit normal, either way round
  int material[kBatch];
};

// A primitive as seen from one frame's camera origin o.
struct PlacedPrimitive {
  const Primitive* p = nullptr;
  Vector3d oc;        // o - centre
  Vector3d ol;        // box only: oc in the box's own axes
  Vector3d inCamera;  // the centre in the camera frame, for culling
  double boundC = 0;  // |oc|^2 - boundingRadius^2: the ray misses the bounding sphere unless
                      // b = oc.d < 0 and b^2 >= |d|^2 boundC (the camera is never inside one)
  double c = 0;       // sphere: |oc|^2 - r^2; cylinder: the same across its axis
};

constexpr size_t kMaxPrimitives = 64;  // per scene: a tile's candidates live in a fixed array

struct Candidates {
  std::array<const PlacedPrimitive*, kMaxPrimitives> list;
  size_t count = 0;
};

struct FrameGeometry {
  Matrix3d rotation;
  Vector3d origin;
  Vector3d roomLo, roomHi;  // roomMin - o, roomMax - o
  std::array<int, 6> roomFaceMaterial{};
  std::vector<PlacedPrimitive> primitives;

  FrameGeometry(const Scene& scene, const Eigen::Isometry3d& pose)
      : rotation(pose.linear()),
        origin(pose.translation()),
        roomLo(scene.roomMin - origin),
        roomHi(scene.roomMax - origin),
        roomFaceMaterial(scene.roomFaceMaterial) {
    primitives.reserve(scene.primitives.size());
    for (const Primitive& p : scene.primitives) {
      PlacedPrimitive placed;
      placed.p = &p;
      placed.oc = origin - p.centre;
      placed.inCamera = rotation.transpose() * (p.centre - origin);
      placed.boundC = placed.oc.squaredNorm() - p.boundingRadius * p.boundingRadius;
      const double radius = p.half.x();
      switch (p.shape) {
        case Shape::box:
          placed.ol = p.worldToLocal * placed.oc;
          break;
        case Shape::sphere:
          placed.c = placed.oc.squaredNorm() - radius * radius;
          break;
        case Shape::cylinder: {
          const int i = (p.axis + 1) % 3, j = (p.axis + 2) % 3;
          placed.c = placed.oc[i] * placed.oc[i] + placed.oc[j] * placed.oc[j] - radius * radius;
          break;
        }
      }
      primitives.push_back(placed);
    }
  }

  // Into `out`, the primitives whose bounding spheres may meet a ray through a camera-frame
  // direction (a, b, 1) with a in [a0, a1], b in [b0, b1]: all but those wholly outside one of the
  // four planes through the camera that bound those rays. The margin absorbs rounding, so this
  // drops only primitives that every such ray misses.
  void cull(double a0, double a1, double b0, double b1, Candidates& out) const {
    const double n0 = std::sqrt(1 + a0 * a0), n1 = std::sqrt(1 + a1 * a1);
    const double m0 = std::sqrt(1 + b0 * b0), m1 = std::sqrt(1 + b1 * b1);
    out.count = 0;
    for (const PlacedPrimitive& placed : primitives) {
      const Vector3d& c = placed.inCamera;
      const double r = placed.p->boundingRadius * (1 + 1e-9) + 1e-9;
      if (c.x() - a0 * c.z() < -r * n0 || a1 * c.z() - c.x() < -r * n1 || c.y() - b0 * c.z() < -r * m0 ||
          b1 * c.z() - c.y() < -r * m1) {
        continue;
      }
      out.list[out.count++] = &placed;
    }
  }
};

// The room from inside: the nearest wall each ray leaves through. Starts every ray's hit.
void hitRoom(const FrameGeometry& g, RayBatch& r) {
  const double lo0 = g.roomLo.x(), lo1 = g.roomLo.y(), lo2 = g.roomLo.z();
  const double hi0 = g.roomHi.x(), hi1 = g.roomHi.y(), hi2 = g.roomHi.z();
  const std::array<int, 6> m = g.roomFaceMaterial;
#pragma omp simd
  for (int k = 0; k < r.count; ++k) {
    const double x = r.dx[k], y = r.dy[k], z = r.dz[k];
    double t = kInfinity, nx = 0, ny = 0, nz = 0;
    int material = -1;
    const double tx = (x > 0 ? hi0 : lo0) / (x != 0 ? x : 1);
    if ((x != 0) & (tx < t)) t = tx, nx = x > 0 ? -1 : 1, material = x > 0 ? m[1] : m[0];
    const double ty = (y > 0 ? hi1 : lo1) / (y != 0 ? y : 1);
    if ((y != 0) & (ty < t)) t = ty, nx = 0, ny = y > 0 ? -1 : 1, material = y > 0 ? m[3] : m[2];
    const double tz = (z > 0 ? hi2 : lo2) / (z != 0 ? z : 1);
    if ((z != 0) & (tz < t)) t = tz, nx = 0, ny = 0, nz = z > 0 ? -1 : 1, material = z > 0 ? m[5] : m[4];
    r.dd[k] = x * x + y * y + z * z;
    r.t[k] = t, r.nx[k] = nx, r.ny[k] = ny, r.nz[k] = nz, r.material[k] = material;
  }
}

// One slab of the box test, for a ray whose local direction and origin components are l and o:
// narrows [tNear, tFar]. A ray parallel to the slab keeps the interval when it runs between the
// two faces and empties it otherwise: `parallelLo` is -inf or +inf accordingly, computed per box
// (branch-free forms, which GCC vectorises).
inline void boxSlab(double l, double o, double half, double parallelLo, int axis, double& tNear, double& tFar,
                    int& nearAxis) {
  const bool parallel = l == 0;
  const double safe = parallel ? 1 : l;
  const double t1 = (-half - o) / safe, t2 = (half - o) / safe;
  const double lo = parallel ? parallelLo : t1 > t2 ? t2 : t1;
  const double hi = parallel ? -parallelLo : t1 > t2 ? t1 : t2;
  if (lo > tNear) tNear = lo, nearAxis = axis;
  if (hi < tFar) tFar = hi;
}

void hitBox(const PlacedPrimitive& placed, RayBatch& r) {
  const Primitive& p = *placed.p;
  const Matrix3d& w = p.worldToLocal;
  const double w00 = w(0, 0), w01 = w(0, 1), w02 = w(0, 2), w10 = w(1, 0), w11 = w(1, 1), w12 = w(1, 2),
               w20 = w(2, 0), w21 = w(2, 1), w22 = w(2, 2);
  const double h0 = p.half.x(), h1 = p.half.y(), h2 = p.half.z();
  const double ol0 = placed.ol.x(), ol1 = placed.ol.y(), ol2 = placed.ol.z();
  const double parallel0 = std::abs(ol0) > h0 ? kInfinity : -kInfinity,
               parallel1 = std::abs(ol1) > h1 ? kInfinity : -kInfinity,
               parallel2 = std::abs(ol2) > h2 ? kInfinity : -kInfinity;
  const double oc0 = placed.oc.x(), oc1 = placed.oc.y(), oc2 = placed.oc.z(), boundC = placed.boundC;
  const int material = p.material;
#pragma omp simd
  for (int k = 0; k < r.count; ++k) {
    const double x = r.dx[k], y = r.dy[k], z = r.dz[k];
    const double b = oc0 * x + oc1 * y + oc2 * z;
    const double l0 = w00 * x + w01 * y + w02 * z, l1 = w10 * x + w11 * y + w12 * z,
                 l2 = w20 * x + w21 * y + w22 * z;
    double tNear = -kInfinity, tFar = kInfinity;
    int nearAxis = -1;
    boxSlab(l0, ol0, h0, parallel0, 0, tNear, tFar, nearAxis);
    boxSlab(l1, ol1, h1, parallel1, 1, tNear, tFar, nearAxis);
    boxSlab(l2, ol2, h2, parallel2, 2, tNear, tFar, nearAxis);
    // tNear > 0 implies some slab set nearAxis. Bitwise &: GCC vectorises these conditions, not &&.
    if ((b < 0) & (b * b >= r.dd[k] * boundC) & (tNear <= tFar) & (tNear > 0) & (tNear < r.t[k])) {
      // The entry face's normal: row nearAxis of worldToLocal, against the ray.
      const double sign = (nearAxis == 0 ? l0 : nearAxis == 1 ? l1 : l2) > 0 ? -1 : 1;
      r.t[k] = tNear;
      r.nx[k] = sign * (nearAxis == 0 ? w00 : nearAxis == 1 ? w10 : w20);
      r.ny[k] = sign * (nearAxis == 0 ? w01 : nearAxis == 1 ? w11 : w21);
      r.nz[k] = sign * (nearAxis == 0 ? w02 : nearAxis == 1 ? w12 : w22);
      r.material[k] = material;
    }
  }
}

void hitSphere(const PlacedPrimitive& placed, const Vector3d& origin, RayBatch& r) {
  const Primitive& p = *placed.p;
  const double radius = p.half.x(), c = placed.c;
  const double oc0 = placed.oc.x(), oc1 = placed.oc.y(), oc2 = placed.oc.z(), boundC = placed.boundC;
  const double o0 = origin.x(), o1 = origin.y(), o2 = origin.z();
  const double c0 = p.centre.x(), c1 = p.centre.y(), c2 = p.centre.z();
  const int material = p.material;
#pragma omp simd
  for (int k = 0; k < r.count; ++k) {
    const double x = r.dx[k], y = r.dy[k], z = r.dz[k], a = r.dd[k];
    const double b = oc0 * x + oc1 * y + oc2 * z;
    const double discriminant = b * b - a * c;
    const bool crosses = (b < 0) & (b * b >= a * boundC) & (discriminant >= 0);
    const double t = (-b - std::sqrt(crosses ? discriminant : 0)) / a;
    if (crosses & (t > 0) & (t < r.t[k])) {
      r.t[k] = t;
      r.nx[k] = (o0 + t * x - c0) / radius;
      r.ny[k] = (o1 + t * y - c1) / radius;
      r.nz[k] = (o2 + t * z - c2) / radius;
      r.material[k] = material;
    }
  }
}

void hitCylinder(const PlacedPrimitive& placed, RayBatch& r) {
  const Primitive& p = *placed.p;
  // Along the axis k and across it (i, j): the batch's arrays picked by axis.
  const int k = p.axis, i = (k + 1) % 3, j = (k + 2) % 3;
  const double* direction[3] = {r.dx, r.dy, r.dz};
  double* normal[3] = {r.nx, r.ny, r.nz};
  const double *di = direction[i], *dj = direction[j], *dk = direction[k];
  double *ni = normal[i], *nj = normal[j], *nk = normal[k];
  const double radius = p.half.x(), halfLength = p.half.y(), c = placed.c;
  const double oci = placed.oc[i], ocj = placed.oc[j], ock = placed.oc[k];
  const double oc0 = placed.oc.x(), oc1 = placed.oc.y(), oc2 = placed.oc.z(), boundC = placed.boundC;
  const int material = p.material;
#pragma omp simd
  for (int n = 0; n < r.count; ++n) {
    const double b0 = oc0 * r.dx[n] + oc1 * r.dy[n] + oc2 * r.dz[n];
    const bool may = (b0 < 0) & (b0 * b0 >= r.dd[n] * boundC);
    const double x = di[n], y = dj[n], z = dk[n];
    double t = r.t[n], hi = ni[n], hj = nj[n], hk = nk[n];
    int hitMaterial = r.material[n];
    // Side: the infinite cylinder, limited to the length.
    const double a = x * x + y * y;
    const double b = oci * x + ocj * y;
    const double discriminant = b * b - a * c;
    const bool side = may & (a > 0) & (discriminant >= 0);
    const double ts = (-b - std::sqrt(side ? discriminant : 0)) / (a > 0 ? a : 1);
    if (side & (ts > 0) & (ts < t) & (std::abs(ock + ts * z) <= halfLength)) {
      t = ts, hi = (oci + ts * x) / radius, hj = (ocj + ts * y) / radius, hk = 0, hitMaterial = material;
    }
    // Caps, the far one first as the scalar loop had it (-1 then +1 along the axis).
    const bool along = may & (z != 0);
    const double safe = z != 0 ? z : 1;
    const double t1 = (-halfLength - ock) / safe, u1 = oci + t1 * x, v1 = ocj + t1 * y;
    if (along & (t1 > 0) & (t1 < t) & !(u1 * u1 + v1 * v1 > radius * radius)) {
      t = t1, hi = 0, hj = 0, hk = -1, hitMaterial = material;
    }
    const double t2 = (halfLength - ock) / safe, u2 = oci + t2 * x, v2 = ocj + t2 * y;
    if (along & (t2 > 0) & (t2 < t) & !(u2 * u2 + v2 * v2 > radius * radius)) {
      t = t2, hi = 0, hj = 0, hk = 1, hitMaterial = material;
    }
    r.t[n] = t, ni[n] = hi, nj[n] = hj, nk[n] = hk, r.material[n] = hitMaterial;
  }
}

void castRays(const FrameGeometry& g, const Candidates& candidates, RayBatch& r) {
  hitRoom(g, r);
  for (size_t n = 0; n < candidates.count; ++n) {
    const PlacedPrimitive& placed = *candidates.list[n];
    switch (placed.p->shape) {
      case Shape::box:
        hitBox(placed, r);
        break;
      case Shape::sphere:
        hitSphere(placed, g.origin, r);
        break;
      case Shape::cylinder:
        hitCylinder(placed, r);
        break;
    }
  }
}

// |cos| of the angle between ray k and the surface normal.
inline double incidenceCosine(const RayBatch& r, int k) {
  return std::abs(r.nx[k] * r.dx[k] + r.ny[k] * r.dy[k] + r.nz[k] * r.dz[k]) / std::sqrt(r.dd[k]);
}

// The scene's materials as arrays, which the shading loop gathers from by material index; the
// checker colours by 2 material + (cell odd).
struct MaterialTable {
  std::vector<double> red, green, blue, cellsPerMetre, waveNumber;

  explicit MaterialTable(const std::vector<Material>& materials) {
    for (const Material& m : materials) {
      for (const Vector3d& colour : {m.colourA, m.colourB}) {
        red.push_back(colour.x()), green.push_back(colour.y()), blue.push_back(colour.z());
      }
      cellsPerMetre.push_back(1 / m.checkerSize);
      waveNumber.push_back(2 * kPi / m.waveLength);
    }
  }
};

// Each ray's colour at its hit (components 0..1) into red, green, blue.
void shade(const FrameGeometry& g, const MaterialTable& table, const Vector3d& light, const RayBatch& r,
           double* red, double* green, double* blue) {
  const double o0 = g.origin.x(), o1 = g.origin.y(), o2 = g.origin.z();
  const double light0 = light.x(), light1 = light.y(), light2 = light.z();
  const double *tableRed = table.red.data(), *tableGreen = table.green.data(), *tableBlue = table.blue.data();
  const double *cellsPerMetre = table.cellsPerMetre.data(), *waveNumber = table.waveNumber.data();
  // The offset keeps checker cell boundaries off the axis-aligned faces (which sit at round numbers).
  const double offset = 0.0137;
#pragma omp simd
  for (int k = 0; k < r.count; ++k) {
    const int m = r.material[k];
    const double x = o0 + r.t[k] * r.dx[k], y = o1 + r.t[k] * r.dy[k], z = o2 + r.t[k] * r.dz[k];
    const double perMetre = cellsPerMetre[m];
    const double cell = floorSmall((x + offset) * perMetre) + floorSmall((y + offset) * perMetre) +
                        floorSmall((z + offset) * perMetre);
    const int colour = 2 * m + (roundToInteger(cell * 0.5) != cell * 0.5 ? 1 : 0);
    const double kw = waveNumber[m];
    const double wave = (fastSin(kw * x) + fastSin(kw * y + 1.3) + fastSin(kw * z + 2.1)) * (1.0 / 3);
    const double l0 = light0 - x, l1 = light1 - y, l2 = light2 - z;
    const double inverseLength = 1 / std::sqrt(l0 * l0 + l1 * l1 + l2 * l2);
    // Lit from the side the camera sees: the normal turned to face the camera.
    const double side = r.nx[k] * r.dx[k] + r.ny[k] * r.dy[k] + r.nz[k] * r.dz[k] > 0 ? -1 : 1;
    const double facing = side * (r.nx[k] * l0 + r.ny[k] * l1 + r.nz[k] * l2) * inverseLength;
    const double factor = (0.85 + 0.15 * wave) * (0.35 + 0.65 * std::max(0.0, facing));
    red[k] = tableRed[colour] * factor;
    green[k] = tableGreen[colour] * factor;
    blue[k] = tableBlue[colour] * factor;
  }
}

inline uint8_t toByte(double v) { return uint8_t(int(roundHalfUp(std::clamp(v, 0.0, 1.0) * 255))); }

// Rounded to whole mm within [0, 65535]; NaN gives 0.
inline uint16_t toMillimetres(double metres) {
  const double mm = metres * 1000;
  return mm > 0 ? uint16_t(int(std::min(roundHalfUp(std::min(mm, 65536.0)), 65535.0))) : 0;
}

// ---- trajectory and noise ----------------------------------------------------------------------

Eigen::Isometry3d cameraPose(double tau) {
  auto wave = [tau](double amplitude, double hertz) { return amplitude * std::sin(2 * kPi * hertz * tau); };
  const double yaw = (wave(8, 0.09) + wave(2, 0.31)) * kDegree;
  const double pitch = (wave(5, 0.15) + wave(1.5, 0.43)) * kDegree;
  const double roll = wave(4, 0.19) * kDegree;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = (Eigen::AngleAxisd(yaw, Vector3d::UnitY()) * Eigen::AngleAxisd(pitch, Vector3d::UnitX()) *
                   Eigen::AngleAxisd(roll, Vector3d::UnitZ()))
                      .toRotationMatrix();
  pose.translation() = Vector3d(wave(0.10, 0.13) + wave(0.04, 0.41), wave(0.06, 0.17) + wave(0.02, 0.47),
                                wave(0.10, 0.11) + wave(0.03, 0.37));
  return pose;
}

// A frame's noise: std::mt19937 seeded with seed_seq{seed, frame}, its raw output made into
// uniform and normal (Box-Muller) variates here rather than by <random>'s distributions, so
// frames are identical with every standard library. Pixels draw in raster order, so a band of
// rows at a time takes its draws, sorts them by the variate they make and turns them into
// variates in vectorised loops, every variate from the draws the sequential order gave it.

// std::mt19937's output sequence (which the C++ standard fixes), made 624 draws at a time: the
// twist and the tempering run as loops that vectorise, where std::mt19937 tempers one draw a call.
class TwisterBlocks {
 public:
  static constexpr int kN = 624, kM = 397;

  TwisterBlocks(uint32_t seed, size_t frame) {
    std::seed_seq sequence{seed, uint32_t(frame)};
    sequence.generate(state_.begin(), state_.end());
    // As [rand.eng.mers] requires: a state that is zero but for the first word's unused low bits
    // becomes 2^31 in that word.
    bool zero = (state_[0] & 0x80000000u) == 0;
    for (int i = 1; i < kN && zero; ++i) zero = state_[i] == 0;
    if (zero) state_[0] = 0x80000000u;
  }

  // The next n draws, in order.
  void take(uint32_t* out, size_t n) {
    while (n > 0) {
      if (used_ == kN) refill();
      const size_t run = std::min(n, size_t(kN - used_));
      std::memcpy(out, &block_[used_], run * sizeof(uint32_t));
      out += run, n -= run, used_ += int(run);
    }
  }

 private:
  // The recurrence: X[i + n] = X[i + m] ^ (Y >> 1) ^ (Y odd ? a : 0), where Y is the top bit of
  // X[i] and the low 31 bits of X[i + 1].
  static uint32_t twist(uint32_t upper, uint32_t lower, uint32_t far) {
    const uint32_t y = (upper & 0x80000000u) | (lower & 0x7fffffffu);
    return far ^ (y >> 1) ^ ((0u - (y & 1u)) & 0x9908b0dfu);
  }

  void refill() {
    uint32_t* x = state_.data();
    for (int i = 0; i < kN - kM; ++i) x[i] = twist(x[i], x[i + 1], x[i + kM]);
    for (int i = kN - kM; i < kN - 1; ++i) x[i] = twist(x[i], x[i + 1], x[i + kM - kN]);
    x[kN - 1] = twist(x[kN - 1], x[0], x[kM - 1]);
#pragma omp simd
    for (int i = 0; i < kN; ++i) {
      uint32_t y = x[i];
      y ^= y >> 11;
      y ^= (y << 7) & 0x9d2c5680u;
      y ^= (y << 15) & 0xefc60000u;
      block_[i] = y ^ (y >> 18);
    }
    used_ = 0;
  }

  std::array<uint32_t, kN> state_{}, block_{};
  int used_ = kN;
};

inline double uniformVariate(uint32_t draw) { return (double(draw) + 0.5) / 4294967296.0; }  // in (0, 1)

// Box-Muller: pair q of normals from draws[2 q] and draws[2 q + 1] into out[2 q] (the cosine
// variate, drawn first) and out[2 q + 1] (the sine one).
void boxMuller(const uint32_t* draws, size_t pairs, double* out) {
#pragma omp simd
  for (size_t q = 0; q < pairs; ++q) {
    const double radius = std::sqrt(-2 * fastLog(uniformVariate(draws[2 * q]))),
                 angle = 2 * kPi * uniformVariate(draws[2 * q + 1]);
    double sine, cosine;
    fastSinCos(angle, sine, cosine);
    out[2 * q] = radius * cosine;
    out[2 * q + 1] = radius * sine;
  }
}

enum class Noise { none, kinect, tof };
constexpr const char* kNoiseNames[] = {"none", "kinect", "tof"};

const double kGrazingCosine = std::cos(80 * kDegree);
constexpr double kKinectLateralPixels = 0.8, kKinectNear = 0.4, kKinectFar = 4.0;
constexpr double kTofNear = 0.5, kTofFar = 4.5, kTofJump = 0.05, kTofDropProbability = 0.25;

// ---- options -----------------------------------------------------------------------------------

struct Options {
  std::string scene;
  size_t frames = 300;
  Noise noise = Noise::kinect;
  uint32_t seed = 1;
  unsigned width = 640, height = 480;
};

std::string sceneList() {
  std::string list;
  for (const SceneEntry& s : kScenes) list += (list.empty() ? "" : ", ") + std::string(s.name);
  return list;
}

unsigned long long parseUnsigned(std::string_view key, std::string_view value, unsigned long long lo,
                                 unsigned long long hi, const std::string& spec) {
  unsigned long long result = 0;
  const char* end = value.data() + value.size();
  auto [ptr, ec] = std::from_chars(value.data(), end, result);
  if (value.empty() || ec != std::errc() || ptr != end || result < lo || result > hi) {
    throw Error(fmt::format("synthetic:{}: {} must be a whole number in [{}, {}], got '{}'", spec, key, lo,
                            hi, value));
  }
  return result;
}

Options parseOptions(const std::string& spec) {
  Options options;
  std::vector<std::string_view> parts;
  std::string_view rest(spec);
  while (true) {
    const size_t comma = rest.find(',');
    parts.push_back(rest.substr(0, comma));
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  options.scene = std::string(parts[0]);
  if (options.scene.empty()) options.scene = "room";
  const bool known = std::any_of(std::begin(kScenes), std::end(kScenes),
                                 [&](const SceneEntry& s) { return options.scene == s.name; });
  if (!known) {
    throw Error(fmt::format("synthetic: unknown scene '{}'; valid scenes: {}", options.scene, sceneList()));
  }
  const char* validKeys = "frames, noise (none|kinect|tof), seed, width, height";  // syntheticOptionKeys' too
  for (size_t i = 1; i < parts.size(); ++i) {
    const size_t equals = parts[i].find('=');
    if (equals == std::string_view::npos) {
      throw Error(fmt::format("synthetic:{}: option '{}' is not key=value; valid keys: {}", spec, parts[i],
                              validKeys));
    }
    const std::string_view key = parts[i].substr(0, equals), value = parts[i].substr(equals + 1);
    if (key == "frames") {
      options.frames = parseUnsigned(key, value, 1, kMaxFrames, spec);
    } else if (key == "seed") {
      options.seed = uint32_t(parseUnsigned(key, value, 0, 4294967295ull, spec));
    } else if (key == "width") {
      options.width = unsigned(parseUnsigned(key, value, 16, 8192, spec));
    } else if (key == "height") {
      options.height = unsigned(parseUnsigned(key, value, 16, 8192, spec));
    } else if (key == "noise") {
      auto found = std::find(std::begin(kNoiseNames), std::end(kNoiseNames), value);
      if (found == std::end(kNoiseNames)) {
        throw Error(fmt::format("synthetic:{}: unknown noise '{}'; valid: none, kinect, tof", spec, value));
      }
      options.noise = Noise(found - std::begin(kNoiseNames));
    } else {
      throw Error(fmt::format("synthetic:{}: unknown option '{}'; valid keys: {}", spec, key, validKeys));
    }
  }
  return options;
}

// ---- the dataset -------------------------------------------------------------------------------

class SyntheticDataset : public RgbdDataset {
 public:
  explicit SyntheticDataset(const Options& options)
      : options_(options), scene_(buildScene(options.scene)), materials_(scene_.materials) {
    if (scene_.primitives.size() > kMaxPrimitives) throw Error("synthetic: too many primitives in the scene");
    const double w = options.width, h = options.height;
    intrinsics_ = {float(525.0 * w / 640), float(525.0 * h / 480), float((w - 1) / 2), float((h - 1) / 2)};
    groundTruth_.resize(options.frames);
    for (size_t i = 0; i < options.frames; ++i) {
      groundTruth_[i].time = double(i) / kFrameRate;
      groundTruth_[i].pose = cameraPose(groundTruth_[i].time);
    }
  }

  std::string description() const override {
    return fmt::format("synthetic:{} ({} frames, {}x{}, noise {}, seed {})", options_.scene, options_.frames,
                       options_.width, options_.height, kNoiseNames[int(options_.noise)], options_.seed);
  }
  uint2 depthSize() const override { return {options_.width, options_.height}; }
  std::optional<Intrinsics> intrinsics() const override { return intrinsics_; }
  std::string intrinsicsSource() const override { return "the synthetic camera"; }
  std::optional<size_t> frameCount() const override { return options_.frames; }
  const Trajectory& groundTruth() const override { return groundTruth_; }

  bool next(RgbdFrame& frame) override {
    if (nextIndex_ >= options_.frames) return false;
    const size_t index = nextIndex_++;
    const StampedPose& pose = groundTruth_[index];
    frame.index = index;
    frame.timestamp = pose.time;
    frame.hasGroundTruth = true;
    frame.groundTruth = pose.pose;
    frame.depthSize = frame.rgbSize = depthSize();
    const size_t pixels = size_t(options_.width) * options_.height;
    frame.depthMm.resize(pixels);
    frame.rgb.resize(pixels * 3);
    render(index, pose.pose, frame);
    return true;
  }

 private:
  static Scene buildScene(const std::string& name) {
    for (const SceneEntry& s : kScenes) {
      if (name == s.name) return s.build();
    }
    return Scene{};  // parseOptions has checked the name
  }

  double rayA(double u) const { return (u - intrinsics_.cx) / intrinsics_.fx; }
  double rayB(double v) const { return (v - intrinsics_.cy) / intrinsics_.fy; }

  // Kinect noise for the next `pixels` pixels (whole rows), into normals_: three normals per
  // pixel (du, dv, axial). Bands of whole tiles hold an even number of pixels, so no normal pair
  // is split between bands but at the end of the frame.
  void drawKinectNoise(TwisterBlocks& engine, size_t pixels) {
    const size_t pairs = (3 * pixels + 1) / 2;
    draws_.resize(2 * pairs);
    normals_.resize(2 * pairs);
    engine.take(draws_.data(), 2 * pairs);
    boxMuller(draws_.data(), pairs, normals_.data());
  }

  // Tof noise for the row of pixels [first, first + width): two uniforms (drop, mix) then a normal
  // (axial) each, so that pixels 2m and 2m + 1 share a normal pair and take six draws: drop, mix,
  // pair, pair, drop, mix. A pair split between rows (odd widths) is kept for the next row.
  void drawTofNoise(TwisterBlocks& engine, size_t first, size_t width) {
    const size_t lo = first / 2, hi = (first + width - 1) / 2, pairs = hi - lo + 1;
    draws_.resize(6 * pairs);
    const size_t carried = lo < nextPair_ ? 1 : 0;
    if (carried) std::copy(carry_.begin(), carry_.end(), draws_.begin());
    engine.take(&draws_[6 * carried], 6 * (pairs - carried));
    std::copy(draws_.end() - 6, draws_.end(), carry_.begin());
    nextPair_ = hi + 1;
    pairDraws_.resize(2 * pairs);
    for (size_t q = 0; q < pairs; ++q) {
      pairDraws_[2 * q] = draws_[6 * q + 2], pairDraws_[2 * q + 1] = draws_[6 * q + 3];
    }
    normals_.resize(2 * pairs);
    boxMuller(pairDraws_.data(), pairs, normals_.data());
    drop_.resize(width), mix_.resize(width), axial_.resize(width);
    for (size_t u = 0; u < width; ++u) {
      const size_t q = (first + u) / 2 - lo, second = (first + u) % 2;
      drop_[u] = uniformVariate(draws_[6 * q + 4 * second]);
      mix_[u] = uniformVariate(draws_[6 * q + 4 * second + 1]);
      axial_[u] = normals_[2 * q + second];
    }
  }

  void render(size_t index, const Eigen::Isometry3d& pose, RgbdFrame& frame) {
    const unsigned width = options_.width, height = options_.height;
    TwisterBlocks engine(options_.seed, index);
    if (options_.noise == Noise::tof) {
      cleanDepth_.resize(size_t(width) * height);
      steep_.resize(size_t(width) * height);
    }
    const FrameGeometry geometry(scene_, pose);
    for (unsigned v0 = 0; v0 < height; v0 += kTile) {
      const unsigned v1 = std::min(v0 + kTile, height);
      if (options_.noise == Noise::kinect) drawKinectNoise(engine, size_t(v1 - v0) * width);
      for (unsigned u0 = 0; u0 < width; u0 += kTile) {
        renderTile(geometry, u0, std::min(u0 + kTile, width), v0, v1, frame);
      }
    }
    if (options_.noise == Noise::tof) addTimeOfFlightNoise(engine, frame);
  }

  void renderTile(const FrameGeometry& g, unsigned u0, unsigned u1, unsigned v0, unsigned v1,
                  RgbdFrame& frame) {
    const unsigned width = options_.width;
    const int tileWidth = int(u1 - u0);
    const bool kinect = options_.noise == Noise::kinect;
    const double fx = intrinsics_.fx, fy = intrinsics_.fy, cx = intrinsics_.cx, cy = intrinsics_.cy;
    const Matrix3d& rotation = g.rotation;
    const double r00 = rotation(0, 0), r01 = rotation(0, 1), r02 = rotation(0, 2), r10 = rotation(1, 0),
                 r11 = rotation(1, 1), r12 = rotation(1, 2), r20 = rotation(2, 0), r21 = rotation(2, 1),
                 r22 = rotation(2, 2);
    RayBatch clean, jittered;
    const int count = clean.count = jittered.count = tileWidth * int(v1 - v0);
    double axial[kBatch];  // kinect: each pixel's axial noise (a normal variate)
    // The image rectangle the tile's rays pass through, widened to its jittered rays for kinect.
    double uLo = u0, uHi = u1 - 1, vLo = v0, vHi = v1 - 1;
    double columnA[kTile];
    for (int n = 0; n < tileWidth; ++n) columnA[n] = (double(u0) + n - cx) / fx;
    for (unsigned v = v0; v < v1; ++v) {
      const int row = int(v - v0) * tileWidth;
      const double b = (double(v) - cy) / fy;
#pragma omp simd
      for (int n = 0; n < tileWidth; ++n) {  // d = R (a, b, 1)
        const double a = columnA[n];
        clean.dx[row + n] = r00 * a + r01 * b + r02;
        clean.dy[row + n] = r10 * a + r11 * b + r12;
        clean.dz[row + n] = r20 * a + r21 * b + r22;
      }
      if (!kinect) continue;
      const double* noise = &normals_[3 * (size_t(v - v0) * width + u0)];  // the band's
#pragma omp simd reduction(min : uLo, vLo) reduction(max : uHi, vHi)
      for (int n = 0; n < tileWidth; ++n) {
        const double uj = double(u0) + n + noise[3 * n] * kKinectLateralPixels,
                     vj = double(v) + noise[3 * n + 1] * kKinectLateralPixels;
        const double a = (uj - cx) / fx, bj = (vj - cy) / fy;
        axial[row + n] = noise[3 * n + 2];
        jittered.dx[row + n] = r00 * a + r01 * bj + r02;
        jittered.dy[row + n] = r10 * a + r11 * bj + r12;
        jittered.dz[row + n] = r20 * a + r21 * bj + r22;
        uLo = std::min(uLo, uj), uHi = std::max(uHi, uj), vLo = std::min(vLo, vj), vHi = std::max(vHi, vj);
      }
    }
    Candidates candidates;
    g.cull(rayA(uLo), rayA(uHi), rayB(vLo), rayB(vHi), candidates);

    castRays(g, candidates, clean);
    double red[kBatch], green[kBatch], blue[kBatch];
    shade(g, materials_, scene_.light, clean, red, green, blue);
    if (kinect) castRays(g, candidates, jittered);
    // Converted over the whole batch, then copied out by rows: loops of one row (16 pixels) are too
    // short for the vector widths GCC picks for bytes.
    uint8_t rgb[3 * kBatch];
    uint16_t depth[kBatch];
    uint8_t steep[kBatch];  // tof: seen at less than the grazing angle
#pragma omp simd
    for (int k = 0; k < count; ++k) {
      rgb[3 * k] = toByte(red[k]), rgb[3 * k + 1] = toByte(green[k]), rgb[3 * k + 2] = toByte(blue[k]);
    }
    if (options_.noise == Noise::none) {
#pragma omp simd
      for (int k = 0; k < count; ++k) depth[k] = toMillimetres(clean.t[k]);
    } else if (options_.noise == Noise::tof) {
#pragma omp simd
      for (int k = 0; k < count; ++k) steep[k] = incidenceCosine(clean, k) >= kGrazingCosine;
    } else {
#pragma omp simd
      for (int k = 0; k < count; ++k) {
        const double z = jittered.t[k];
        const bool valid =
            (z >= kKinectNear) & (z <= kKinectFar) & (incidenceCosine(jittered, k) >= kGrazingCosine);
        depth[k] = valid ? toMillimetres(z + axial[k] * kinectDepthSigma(z)) : 0;
      }
    }
    for (unsigned v = v0; v < v1; ++v) {
      const int row = int(v - v0) * tileWidth;
      const size_t first = size_t(v) * width + u0;
      std::memcpy(&frame.rgb[3 * first], &rgb[3 * row], 3 * size_t(tileWidth));
      if (options_.noise == Noise::tof) {
        std::memcpy(&cleanDepth_[first], &clean.t[row], sizeof(double) * tileWidth);
        std::memcpy(&steep_[first], &steep[row], tileWidth);
      } else {
        std::memcpy(&frame.depthMm[first], &depth[row], sizeof(uint16_t) * tileWidth);
      }
    }
  }

  void addTimeOfFlightNoise(TwisterBlocks& engine, RgbdFrame& frame) {
    const int width = int(options_.width), height = int(options_.height);
    nextPair_ = 0;
    for (int v = 0; v < height; ++v) {
      const size_t first = size_t(v) * width;
      drawTofNoise(engine, first, width);
      const double *drops = drop_.data(), *mixes = mix_.data(), *normals = axial_.data();
      const uint8_t* steep = &steep_[first];
      // A neighbour outside the image counts as one at the pixel's own depth: no jump.
      const double* row = &cleanDepth_[first];
      const double* up = v > 0 ? row - width : row;
      const double* down = v + 1 < height ? row + width : row;
      uint16_t* depth = &frame.depthMm[first];
#pragma omp simd
      for (int u = 0; u < width; ++u) {
        const double mix = mixes[u], axial = normals[u];
        double z = row[u];
        // The 4-neighbour across the largest depth jump (the first of equal ones): a ToF pixel
        // straddling an edge integrates light from both surfaces and reports a depth in between.
        const double left = row[u > 0 ? u - 1 : u], right = row[u + 1 < width ? u + 1 : u];
        double jump = 0, other = z;
        if (std::abs(left - z) > jump) jump = std::abs(left - z), other = left;
        if (std::abs(right - z) > jump) jump = std::abs(right - z), other = right;
        if (std::abs(up[u] - z) > jump) jump = std::abs(up[u] - z), other = up[u];
        if (std::abs(down[u] - z) > jump) jump = std::abs(down[u] - z), other = down[u];
        const bool mixed = jump > kTofJump;
        z = mixed ? z + mix * (other - z) : z;
        const bool valid =
            (steep[u] != 0) & !(mixed & (drops[u] < kTofDropProbability)) & (z >= kTofNear) & (z <= kTofFar);
        depth[u] = valid ? toMillimetres(z + axial * tofDepthSigma(z)) : 0;
      }
    }
  }

  Options options_;
  Scene scene_;
  MaterialTable materials_;
  Intrinsics intrinsics_{};
  Trajectory groundTruth_;
  size_t nextIndex_ = 0;
  // The noise of the band (kinect) or row (tof) in hand (see drawKinectNoise, drawTofNoise) and, for
  // tof, the frame's exact depth and whether it is seen at less than the grazing angle; kept
  // between frames to reuse the allocations.
  std::vector<uint32_t> draws_, pairDraws_;
  std::vector<double> normals_, drop_, mix_, axial_, cleanDepth_;
  std::array<uint32_t, 6> carry_{};  // tof: the last pair's draws, for a pair split between rows
  size_t nextPair_ = 0;              // tof: the first pair not yet drawn
  std::vector<uint8_t> steep_;
};

}  // namespace

std::vector<std::string> syntheticSceneNames() {
  std::vector<std::string> names;
  for (const SceneEntry& s : kScenes) names.push_back(s.name);
  return names;
}

std::vector<std::string> syntheticOptionKeys() { return {"frames", "noise", "seed", "width", "height"}; }

std::unique_ptr<RgbdDataset> openSyntheticDataset(const std::string& sceneAndOptions) {
  return std::make_unique<SyntheticDataset>(parseOptions(sceneAndOptions));
}

}  // namespace slamperf
