// RGB-D datasets: a stream of depth (+ colour) frames with optional ground truth, opened from a
// spec string. Frames are produced one at a time (rendered or read from disk on demand), so memory
// does not grow with the length of a sequence.
//
// Specs:
//   synthetic:<scene>[,key=value...]  built-in procedural scene, no files (see below), e.g.
//                                     synthetic:room,frames=100,noise=tof,seed=3
//   tum:<dir>[,key=value...]          TUM RGB-D layout (also ICL-NUIM's TUM-compatible release),
//                                     e.g. tum:/data/fr1_rpy,undistort=yes,time=colour
//   raw:<file>                        SLAMBench .raw
// A spec's options are its trailing `,key=value` parts; a repeated key takes its last value. A
// kernel set may declare default options (KernelSetDescriptor::datasetDefaults), which
// withDefaultOptions adds under the spec's own.
//
// ---- synthetic:<scene> --------------------------------------------------------------------------
// Scenes: `room` and `office`. World frame = the first camera frame (x right, y down, z forward,
// metres); frame 0's pose is the identity. Each scene is a closed room, side walls at x = +-0.95,
// floor y = +0.65, ceiling y = -0.75 (so the first camera sees both), back wall z = 1.95 (front
// wall z = -0.6, never in view), with objects of several shapes, orientations and depths so that
// ICP is well conditioned in all 6 DoF:
//   room:   a crate turned 25 deg on the floor, a tall box turned -15 deg, a sphere of radius
//           0.20 m centred (0.05, 0.10, 1.30) on a cylindrical pedestal, a sphere of radius 0.14 m
//           hanging on the left, a standing and a lying cylinder, a shelf on the left wall and a
//           pipe along the ceiling.
//   office: a low desk (top + 4 cylindrical legs), a monitor turned 10 deg, a lamp globe, a
//           cabinet, a bin and a ball.
// All geometry the camera sees lies in x, y in [-0.95, 0.95], z in [0.3, 1.95] (it fits a 2 m
// TSDF volume centred 1 m in front of the first camera). Surfaces carry procedural colour (a 3D
// checker of two colours per surface, times a gentle sinusoidal variation) under Lambertian shading
// from a fixed point light at (0, -0.7, 0.7) with ambient 0.35, so colour does not depend on the
// viewpoint (brightness constancy holds) and photometric trackers find gradients everywhere.
//
// Camera: 640x480, fx = fy = 525, cx = 319.5, cy = 239.5; pixel (u, v) looks along
// ((u - cx) / fx, (v - cy) / fy, 1) (pixel centres at integer coordinates). Other sizes
// (width/height options) scale fx by width/640 and fy by height/480 and keep the principal point
// at the image centre: cx = (width - 1) / 2, cy = (height - 1) / 2. Depth is z in the camera
// frame (not the ray length), rounded to whole mm. Colour is noise-free and registered to depth.
//
// Trajectory (camera to world, tau = frame / 30 s; sums of sines, so bounded for any length):
//   x = 0.10 sin(2 pi 0.13 tau) + 0.04 sin(2 pi 0.41 tau)    (|x| < 0.14 m)
//   y = 0.06 sin(2 pi 0.17 tau) + 0.02 sin(2 pi 0.47 tau)    (|y| < 0.08 m)
//   z = 0.10 sin(2 pi 0.11 tau) + 0.03 sin(2 pi 0.37 tau)    (|z| < 0.13 m)
//   yaw (about y)   = 8 deg sin(2 pi 0.09 tau) + 2 deg sin(2 pi 0.31 tau)
//   pitch (about x) = 5 deg sin(2 pi 0.15 tau) + 1.5 deg sin(2 pi 0.43 tau)
//   roll (about z)  = 4 deg sin(2 pi 0.19 tau);   R = Ry(yaw) Rx(pitch) Rz(roll)
// At most ~6 mm and ~0.3 deg between frames at 30 Hz. Timestamps are frame / 30 s; ground truth
// is the exact pose the frame was rendered with.
//
// `synthetic` alone means synthetic:room. Options: frames (default 300, at most 10^6), noise =
// none | kinect | tof (default kinect), seed (default 1, unsigned 32-bit), width, height (default
// 640x480, each 16..8192). Noise is reproducible: frame i's generator is std::mt19937 seeded with
// std::seed_seq{seed, i}; normal and uniform variates are
// computed from its raw output here (Box-Muller), not with <random>'s distributions, whose
// algorithms differ between standard libraries.
//   none:   exact depth (rounded to mm).
//   kinect: Kinect v1 (structured light), after Nguyen, Izadi, Lovell (3DIMPVT 2012):
//           lateral noise: the depth ray is cast through (u + du, v + dv), du, dv ~ N(0, 0.8 px);
//           axial noise: z += N(0, sigma(z)), sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m;
//           then rounded to whole mm; no reading (0) where the surface is seen at more than 80 deg
//           from its normal, or z < 0.4 m, or z > 4.0 m.
//   tof:    time-of-flight (Kinect v2-like): axial noise z += N(0, 0.0005 + 0.001 z m) (1.5 mm at
//           1 m, 2.5 mm at 2 m); flying pixels: a pixel whose 4-neighbour depth differs by more than
//           0.05 m is a mixed pixel: dropped (0) with probability 0.25, else given the depth
//           z + a (z_neighbour - z), a ~ U(0, 1), towards the neighbour with the largest jump (so
//           a band about 2 px wide of points in mid-air along every depth edge); no reading at
//           more than 80 deg from the normal or outside [0.5, 4.5] m; rounded to whole mm.
//
// ---- tum:<dir>[,key=value...] --------------------------------------------------------------------
// Options (a spec without them reads the folder as recorded):
//   undistort = no | yes (default no): correct the lens distortion (below) in colour and depth;
//   time = depth | colour (default depth): which image's timestamp stamps a frame, and at which
//          time its ground-truth pose is looked up.
// The directory is what precedes the options, so a folder name may hold commas (not ",key=value").
// rgb.txt and depth.txt (lines `timestamp filename`, '#' comments), groundtruth.txt optional. Each
// depth frame is paired with the nearest rgb frame within 0.02 s (depth frames without one are
// skipped; with time=depth an rgb frame may serve two depth frames, with time=colour only the
// nearer of the two is kept, so that no two frames share a time) and with the nearest ground-truth
// pose within 0.02 s of the frame's timestamp (hasGroundTruth false otherwise; no interpolation, as
// TUM's tools). ORB-SLAM2 and TUM's associate.py stamp a pair with the colour time; freiburg's
// colour images are taken up to ~15 ms before their depth images. Without rgb.txt frames carry the
// depth time whatever `time` says.
// Depth values / 5000 = metres, converted to mm as round(v / 5). The colour image must have the
// depth image's size (TUM's are registered). Lists are read when the dataset opens, images when
// their frame is read.
// ICL-NUIM's TUM-compatible release: `associations.txt` (`t depth/N.png t rgb/N.png`, or rgb
// first, told apart by which path lies under depth/) replaces rgb.txt/depth.txt when present; a
// `*.gt.freiburg` file (first column = frame number N of depth/N.png) is the ground truth when
// groundtruth.txt is absent; its poses are restamped with the frames' timestamps (ICL's are frame
// numbers too, so timestamps then count frames, not seconds).
// Every list must be in time order (associations.txt and *.gt.freiburg too): a line earlier than
// the one before, or repeating its time, is an Error naming the line; so is a list that names no
// images. Every image must have the first depth image's size (checked before it is decoded).
// Intrinsics and lens distortion: from `camera.txt` in the folder when present (one line
// `fx fy cx cy [k1 k2 p1 p2 k3]`, '#' comments; see readCameraFile; without the five coefficients
// the camera has no distortion), else from the directory's own name (its last component), as TUM
// publishes them (k1 k2 p1 p2 k3 being its d0..d4):
//   fr1/freiburg1 517.3 516.5 318.6 255.3, distortion 0.2624 -0.9531 -0.0054 0.0026 1.1633;
//   fr2/freiburg2 520.9 521.0 325.1 249.7, distortion 0.2312 -0.7849 -0.0033 -0.0001 0.9172;
//   fr3/freiburg3 535.4 539.2 320.1 247.6 (its images are already undistorted);
//   ICL-NUIM (a *.gt.freiburg file present, or a name containing icl, living_room, office_room or
//   _frei_png) 481.2 480.0 319.5 239.5 (ICL states fy = -480 in its own y-up convention; its PNGs
//   are y down, so fy is positive here), no distortion;
//   otherwise TUM's default 525 525 319.5 239.5, no distortion.
// With undistort=yes a frame's images are remapped (datasets/undistort.h) to the pinhole camera of
// the same intrinsics: colour bilinearly, depth from the nearest pixel (never a blend across an
// edge). TUM's depth images are registered to the colour camera, so one map serves both. A camera
// without distortion reads the same either way.
//
// ---- raw:<file> ----------------------------------------------------------------------------------
// SLAMBench .raw: per frame uint32 w, uint32 h, w*h uint16 depth (mm), uint32 w, uint32 h, w*h*3
// RGB bytes, all little-endian. No intrinsics, no ground truth, timestamps frame / 30 s. The frame
// count is known when the file size is a whole number of frames of the first frame's sizes. Each
// side must be 1..8192 and every frame the first one's size; a header's sizes are checked against
// what is left of the file before anything is allocated (errors name the frame and byte offset).
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/types.h"
#include "datasets/undistort.h"
#include "trajectory.h"

namespace slamperf {

struct RgbdFrame {
  size_t index = 0;      // 0, 1, 2, ... in the order frames are delivered
  double timestamp = 0;  // seconds (ICL-NUIM: frame number)
  uint2 depthSize{0, 0};
  std::vector<uint16_t> depthMm;  // millimetres, 0 = no reading
  uint2 rgbSize{0, 0};
  std::vector<uint8_t> rgb;  // 8-bit RGB, interleaved; empty if the dataset has none
  bool hasGroundTruth = false;
  Eigen::Isometry3d groundTruth = Eigen::Isometry3d::Identity();  // camera to world, when known
};

// The kinds of dataset: each set's descriptor names the kind it reads, and `list` shows each kind
// with its specs. A kind has its own frame type and opener (openRgbdDataset for "rgbd").
struct DatasetKind {
  std::string name;                // "rgbd"
  std::string description;         // "RGB-D stream: depth (mm) + colour frames"
  std::vector<std::string> specs;  // the accepted specs, one help line each
};
const std::vector<DatasetKind>& datasetKinds();

// What every dataset, of any kind, tells the harness.
class Dataset {
 public:
  virtual ~Dataset() = default;
  // e.g. "tum:/data/fr1_rpy_250 (250 frames, 640x480, TUM freiburg1 intrinsics)"
  virtual std::string description() const = 0;
  virtual std::optional<size_t> frameCount() const = 0;
  // The full ground truth, empty when there is none.
  virtual const Trajectory& groundTruth() const = 0;
};

// The "rgbd" kind.
class RgbdDataset : public Dataset {
 public:
  virtual uint2 depthSize() const = 0;
  // Of the depth image; nullopt when the format has none (raw).
  virtual std::optional<Intrinsics> intrinsics() const = 0;
  // Where intrinsics() come from, for the console and summary.json, e.g. "TUM freiburg1, from the
  // folder name 'fr1_rpy_250'" or "/data/seq/camera.txt"; empty when there are none.
  virtual std::string intrinsicsSource() const = 0;
  // What was done to the recorded images' lens distortion, for the camera line and summary.json,
  // e.g. "lens distortion corrected: k1 0.2624 ..."; empty when they are read as recorded.
  virtual std::string distortionCorrection() const { return ""; }
  // Fills `frame` (reusing its buffers) with the next frame; false at the end. Throws Error
  // (naming the file, and line where there is one) on bad data.
  virtual bool next(RgbdFrame& frame) = 0;
};

// Opens a dataset from its spec (see the top of this file). An unknown scheme, scene or option is
// an Error listing the valid ones.
std::unique_ptr<RgbdDataset> openRgbdDataset(const std::string& spec);

// A spec's `key=value` option.
struct DatasetOption {
  std::string key, value;
};
// `text` ("<head>,k=v,k=v") taken apart into its head and its trailing `,key=value` parts, in order.
std::vector<DatasetOption> splitTrailingOptions(const std::string& text, std::string& head);
// The option keys a spec of `scheme` takes ("synthetic", "tum", "carmen", ...); none for an unknown
// scheme. "synthetic" names a scheme of two kinds (an RGB-D scene, a laser world): both kinds' keys.
std::vector<std::string> datasetOptionKeys(const std::string& scheme);
// `spec` with those of `defaults` appended that its scheme takes and the spec does not set itself,
// e.g. ("tum:/d,time=depth", {undistort=yes, time=colour}) -> "tum:/d,time=depth,undistort=yes".
// A default that the scheme does not take is left out, so that one set's defaults suit every kind
// of spec (undistort on synthetic:); the spec's own options are checked when it opens.
std::string withDefaultOptions(const std::string& spec, const std::vector<DatasetOption>& defaults);

// The concrete datasets, which openRgbdDataset dispatches to; each takes the spec's part after
// the scheme's colon; and the option keys each takes.
std::unique_ptr<RgbdDataset> openSyntheticDataset(const std::string& sceneAndOptions);
std::unique_ptr<RgbdDataset> openTumDataset(const std::string& directoryAndOptions);
std::unique_ptr<RgbdDataset> openRawDataset(const std::string& path);
std::vector<std::string> syntheticOptionKeys();
std::vector<std::string> tumOptionKeys();

// A camera file: one line `fx fy cx cy [k1 k2 p1 p2 k3]` (pixels, of the depth image; fx, fy > 0;
// the lens distortion of the OpenCV model, zero when absent), blank lines and '#' comments allowed.
// Anything else is an Error naming the file and line.
struct CameraFile {
  Intrinsics intrinsics{};
  LensDistortion distortion;
};
CameraFile readCameraFile(const std::string& path);

// The names accepted after "synthetic:".
std::vector<std::string> syntheticSceneNames();

// Standard deviation (m) of the synthetic noise models' axial noise at depth z (m).
inline double kinectDepthSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }
inline double tofDepthSigma(double z) { return 0.0005 + 0.001 * z; }

// Appends one frame in SLAMBench .raw layout. A frame without colour gets a black image of the
// depth image's size (readers of .raw expect one). Throws Error if the stream fails.
void appendRawFrame(std::ostream& out, const RgbdFrame& frame);

}  // namespace slamperf
