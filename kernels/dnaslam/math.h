// DNA-SLAM's per-pixel math, written once for every backend: C++ (cpp, openmp), CUDA and OpenCL C
// all compile this file (the dialect of common/portable.h: free functions prefixed dna_, structs
// of floats and float arrays, float2/float4, images as a pointer and a width). Each function
// computes one pixel; backends only loop, launch and reduce.
//
// The method: DVO's dense RGB-D odometry (Kerl, Sturm, Cremers, ICRA and IROS 2013) with DNA-SLAM's
// noise-aware weighting of the depth term (Wasenmüller, Ansari, Stricker, ACCV workshops 2016).
// Every reference pixel x with depth Z1(x) is back-projected, p = Z1(x) K^-1 (x, 1), moved into the
// current camera by the estimate T (reference -> current), q = R p + t, and projected, x' = pi(q).
// Its residual has two rows:
//     r_I = I2(x') - I1(x)                 photometric (intensity in [0, 1])
//     r_Z = Z2(x') - q_z                   geometric (metres)
// with I2 and Z2 looked up bilinearly at x'. The estimate minimises
// sum_x w_x r~_x^T Sigma^-1 r~_x over T, where r~ = (r_I, s_x r_Z) and
//     Sigma   the 2x2 covariance of r~ over the image (estimated, so that intensity and metres need
//             no hand-set relative weight; see dna_scaleTerms),
//     w_x     the robust weight: 1 (weighting=none: Gaussian residuals) or the bivariate Student-t
//             weight (nu + 2) / (nu + r~^T Sigma^-1 r~), nu = 5 (tdist, as DVO),
//     s_x     1 (none, tdist), or 1 / sigma_x (dna), the geometric residual's own standard deviation:
//             sigma_x^2 = sd(Z1(x))^2 + sd(Z2(x'))^2 + e^2 (B1(x)^2 + B2(x')^2),
//             sd(z) = sigma0 + sigma1 z + sigma2 z^2, and B the depth break (dna_depthBreak): how
//             far a pixel's depth lies off the line through its two neighbours, along x plus along
//             y, |Z(x-1) - 2 Z(x) + Z(x+1)| + |Z(y-1) - 2 Z(y) + Z(y+1)| (B2 at the pixel nearest x').
// Why dna's sigma_x: the two depths in r_Z carry the sensor's axial noise, which for a
// time-of-flight camera grows linearly with depth (sd: 0.5 mm + 1 mm/m by default, the synthetic
// tof model's and about Kinect v2's; structured light's grows with z^2, sigma2); and next to a depth
// edge a time-of-flight pixel may be a mixed ("flying") pixel between foreground and background,
// and a depth looked up there is wrong by about the jump. B is about the jump at such pixels and
// about 0 on any plane, however slanted. (|grad Z|, the first version here, also grows on slanted
// planes: it took the floor and the walls seen at grazing angles out of the geometric term and
// doubled the drift on the synthetic room's tof noise; B halves it instead.) Dividing r_Z by
// sigma_x makes those pixels count little in the geometric term (their photometric row is
// untouched), while Sigma, estimated on the scaled residuals, keeps the balance between the rows; a
// constant factor in sigma_x therefore changes nothing, only its variation over the image does.
//
// Gauss-Newton: T <- exp(delta) T (delta = (v, w), translation first, applied on the left), with
// delta solving (sum w J~^T Sigma^-1 J~) delta = -sum w J~^T Sigma^-1 r~, J~ = d r~ / d delta.
// The image gradients in J~: grad I2 is the central-difference gradient of I2 (the gradients
// kernel's), interpolated bilinearly at x', as DVO: smoother than the derivative of the bilinear
// intensity, which is constant over each pixel cell and made the synthetic room's drift 40% larger.
// grad Z2 is the exact derivative of the bilinear depth that r_Z uses, from the four depth samples
// the lookup reads anyway (as accurate as interpolated central differences there, and two fewer
// planes to look up: the residuals kernel is bound by its gathers on a CPU). B2(x') is the nearest
// pixel's (it only sets a weight). With

// Sigma^-1 = M M^T (M lower triangular) the whitened residual e = M^T r~ and rows E = M^T J~ turn
// each pixel's terms into w E^T E and w E^T e (dna_normalTerms).
#ifndef SLAMPERF_DNASLAM_MATH_H
#define SLAMPERF_DNASLAM_MATH_H

#if !defined(__OPENCL_C_VERSION__) && !defined(__OPENCL_VERSION__)
#include "common/portable.h"
#endif

SLAMPERF_NAMESPACE_BEGIN(dnaslam)

// Pinhole intrinsics of one pyramid level: pixel (x, y) looks along ((x - cx) / fx, (y - cy) / fy, 1),
// pixel centres at integer coordinates.
typedef struct DnaCamera {
  float fx, fy, cx, cy;
} DnaCamera;

// The reference -> current camera transform: q = R p + t, R row-major.
typedef struct DnaWarp {
  float r[9];
  float t[3];
} DnaWarp;

// One pixel's 2x6 Jacobian d(r_I, r_Z) / d delta (before dna's scaling of the geometric row).
typedef struct DnaJacobian {
  float i[6];
  float z[6];
} DnaJacobian;

// dna's geometric uncertainty (see the top of this file); `enabled` 0 gives s_x = 1.
typedef struct DnaUncertainty {
  float sigma0;  // m
  float sigma1;  // m per m of depth
  float sigma2;  // m per m^2 of depth
  float edge;    // e: the depth break's factor
  int enabled;
} DnaUncertainty;

// Sigma^-1 = M M^T, M = [m11 0; m21 m22], and the Student-t degrees of freedom (nu <= 0: no robust
// weights, w = 1).
typedef struct DnaWhitening {
  float m11, m21, m22;
  float nu;
} DnaWhitening;

// A residual pixel is a float4: (r_I, r_Z, s, valid), valid 1 or 0; an invalid pixel is all 0 and so
// is its Jacobian, so that reductions may add every pixel.

// Images of several values per pixel hold them in planes, value k of pixel i at k * pixels + i, so
// that a loop over pixels reads and writes each value contiguously (in SIMD lanes on a CPU,
// coalesced on a GPU): a gradient image dna_gradientPixel's 2 values and dna_depthBreakPixel's
// (dI/dx, dI/dy, B), a Jacobian image the photometric row's 6 entries, then the geometric row's.
#define DNA_GRADIENT_PLANES 3
#define DNA_JACOBIAN_PLANES 12

// The normal equations' sums (dna_normalTerms): [0..20] the upper triangle of sum w E^T E
// (row-major), [21..26] sum w E^T e, [27] sum w |e|^2, [28] valid pixels, [29] sum of r_I^2 over them.
#define DNA_NORMAL_TERMS 30
#define DNA_NORMAL_RHS 21
#define DNA_NORMAL_ERROR 27
#define DNA_NORMAL_VALID 28
#define DNA_NORMAL_PHOTOMETRIC 29

// A warped point nearer than this (m) to the current camera's plane has no residual.
#define DNA_MIN_WARPED_DEPTH 1e-3f

// ---- small helpers ----

// Selects, where GCC calls libm for fminf and fmaxf and then does not vectorise a loop.
// The larger of v and lo (NaN gives lo), the smaller of v and hi.
SLAMPERF_FN float dna_atLeast(float v, float lo) { return v > lo ? v : lo; }
SLAMPERF_FN float dna_atMost(float v, float hi) { return v < hi ? v : hi; }
// v clamped to [lo, hi]; NaN gives lo.
SLAMPERF_FN float dna_clamp(float v, float lo, float hi) { return dna_atMost(dna_atLeast(v, lo), hi); }

SLAMPERF_FN float dna_bilinear(float v00, float v10, float v01, float v11, float ax, float ay) {
  return (1.0f - ay) * ((1.0f - ax) * v00 + ax * v10) + ay * ((1.0f - ax) * v01 + ax * v11);
}

// The derivatives of dna_bilinear along x and along y (per pixel).
SLAMPERF_FN float dna_bilinearDx(float v00, float v10, float v01, float v11, float ay) {
  return (1.0f - ay) * (v10 - v00) + ay * (v11 - v01);
}
SLAMPERF_FN float dna_bilinearDy(float v00, float v10, float v01, float v11, float ax) {
  return (1.0f - ax) * (v01 - v00) + ax * (v11 - v10);
}

// The bilinear interpolation of image[j .. j + 1, j + width .. j + width + 1] (a pixel and its right,
// lower and lower right neighbours) at (ax, ay) from the first.
SLAMPERF_FN float dna_bilinearAt(SLAMPERF_GLOBAL const float* image, int j, int width, float ax, float ay) {
  return dna_bilinear(image[j], image[j + 1], image[j + width], image[j + width + 1], ax, ay);
}

// ---- preprocessing ----

// Intensity in [0, 1] of an 8-bit RGB pixel: ITU-R BT.601 luma, as OpenCV's RGB2GRAY.
SLAMPERF_FN float dna_intensity(SLAMPERF_GLOBAL const unsigned char* rgb, int pixel) {
  const float r = rgb[3 * pixel], g = rgb[3 * pixel + 1], b = rgb[3 * pixel + 2];
  return (0.299f * r + 0.587f * g + 0.114f * b) * (1.0f / 255.0f);
}

// Depth in metres, 0 (no reading) outside [minDepth, maxDepth].
SLAMPERF_FN float dna_depthMetres(SLAMPERF_GLOBAL const unsigned short* depthMm, int pixel, float minDepth,
                                  float maxDepth) {
  const float z = depthMm[pixel] / 1000.0f;
  return ((z >= minDepth) & (z <= maxDepth)) ? z : 0.0f;
}

// ---- pyramid: pixel (x, y) of the half-size level is the 2x2 block at (2x, 2y) ----

SLAMPERF_FN float dna_downsampleIntensity(SLAMPERF_GLOBAL const float* in, int inWidth, int x, int y) {
  const int i = 2 * x + inWidth * 2 * y;
  return 0.25f * ((in[i] + in[i + 1]) + (in[i + inWidth] + in[i + inWidth + 1]));
}

// The mean of the block's valid depths (0 where it has none), as DVO: an edge block gets a depth
// between foreground and background, which dna's depth break then marks.
SLAMPERF_FN float dna_downsampleDepth(SLAMPERF_GLOBAL const float* in, int inWidth, int x, int y) {
  const int i = 2 * x + inWidth * 2 * y;
  const float a = in[i], b = in[i + 1], c = in[i + inWidth], d = in[i + inWidth + 1];
  const float sum = (a + b) + (c + d);
  const float count = (float)(a > 0) + (float)(b > 0) + (float)(c > 0) + (float)(d > 0);
  return count > 0 ? sum / count : 0.0f;
}

// ---- gradients ----

// A derivative along one axis from the samples before, at and after the pixel, each neighbour used
// only where it exists: central when both do, one-sided when one does.
SLAMPERF_FN float dna_derivative(float before, int haveBefore, float centre, float after, int haveAfter) {
  return (haveBefore & haveAfter) ? 0.5f * (after - before)
         : haveAfter              ? after - centre
         : haveBefore             ? centre - before
                                  : 0.0f;
}

// (dI/dx, dI/dy) of a pixel from its own and its 4 neighbours' intensity, has* saying which
// neighbours exist.
SLAMPERF_FN float2 dna_gradientOf(float i, float iLeft, float iRight, float iUp, float iDown, int hasLeft,
                                  int hasRight, int hasUp, int hasDown) {
  return make_float2(dna_derivative(iLeft, hasLeft, i, iRight, hasRight), dna_derivative(iUp, hasUp, i, iDown, hasDown));
}

// How far a pixel's depth is from the line through its neighbours: |Z(x-1) - 2 Z(x) + Z(x+1)| plus
// the same along y (where both neighbours have depth). About 0 on a plane however slanted; about
// the jump next to a depth edge and at a mixed (flying) pixel between foreground and background.
SLAMPERF_FN float dna_depthBreak(float z, float zLeft, float zRight, float zUp, float zDown, int hasLeft, int hasRight,
                                 int hasUp, int hasDown) {
  const int x = hasLeft & hasRight & (zLeft > 0) & (zRight > 0), y = hasUp & hasDown & (zUp > 0) & (zDown > 0);
  const float bx = x ? fabsf(zLeft - 2.0f * z + zRight) : 0.0f, by = y ? fabsf(zUp - 2.0f * z + zDown) : 0.0f;
  return z > 0 ? bx + by : 0.0f;
}

// Writes a pixel's gradient and depth break into a gradient image (pixels per plane).
SLAMPERF_FN void dna_storeGradient(SLAMPERF_GLOBAL float* planes, int pixels, int i, float2 g, float depthBreak) {
  planes[i] = g.x;
  planes[pixels + i] = g.y;
  planes[2 * pixels + i] = depthBreak;
}

// dna_gradientOf for pixel (x, y) of this level's intensity.
SLAMPERF_FN float2 dna_gradientPixel(SLAMPERF_GLOBAL const float* intensity, int width, int height, int x, int y) {
  const int i = x + width * y;
  const int hasLeft = x > 0, hasRight = x < width - 1, hasUp = y > 0, hasDown = y < height - 1;
  const int left = hasLeft ? i - 1 : i, right = hasRight ? i + 1 : i;
  const int up = hasUp ? i - width : i, down = hasDown ? i + width : i;
  return dna_gradientOf(intensity[i], intensity[left], intensity[right], intensity[up], intensity[down], hasLeft,
                        hasRight, hasUp, hasDown);
}

// dna_depthBreak for pixel (x, y) of this level's depth.
SLAMPERF_FN float dna_depthBreakPixel(SLAMPERF_GLOBAL const float* depth, int width, int height, int x, int y) {
  const int i = x + width * y;
  const int hasLeft = x > 0, hasRight = x < width - 1, hasUp = y > 0, hasDown = y < height - 1;
  const int left = hasLeft ? i - 1 : i, right = hasRight ? i + 1 : i;
  const int up = hasUp ? i - width : i, down = hasDown ? i + width : i;
  return dna_depthBreak(depth[i], depth[left], depth[right], depth[up], depth[down], hasLeft, hasRight, hasUp, hasDown);
}

// ---- residuals ----

// The Jacobian row (b, q x b) of a residual whose derivative with respect to the warped point q is
// b: dq / d delta = [I | -[q]x] for q <- exp(delta) q, and b^T (-[q]x) w = (q x b) . w.
// Entry k of the row goes to row[k * stride].
SLAMPERF_FN void dna_jacobianRow(float bx, float by, float bz, float qx, float qy, float qz,
                                 SLAMPERF_GLOBAL float* row, int stride) {
  row[0] = bx;
  row[stride] = by;
  row[2 * stride] = bz;
  row[3 * stride] = qy * bz - qz * by;
  row[4 * stride] = qz * bx - qx * bz;
  row[5 * stride] = qx * by - qy * bx;
}

// dna's s_x = 1 / sigma_x for reference depth z1 and depth break break1 and the current frame's
// depth z2 and depth break break2 at x' (see the top of this file).
SLAMPERF_FN float dna_geometricScale(DnaUncertainty u, float z1, float break1, float z2, float break2) {
  const float sd1 = u.sigma0 + (u.sigma1 + u.sigma2 * z1) * z1, sd2 = u.sigma0 + (u.sigma1 + u.sigma2 * z2) * z2;
  const float breaks = break1 * break1 + break2 * break2;
  const float variance = (sd1 * sd1 + sd2 * sd2) + u.edge * u.edge * breaks;
  return u.enabled ? 1.0f / sqrtf(variance) : 1.0f;
}

// The residual of reference pixel (x, y) (all images of this level, width x height) under the
// warp, and its Jacobian's entry k in jacobian[k * stride] (into a Jacobian image: the pixel's first
// entry and the plane size; into 12 floats: stride 1). Valid where the pixel has depth, its warped
// point lies in front of the current camera and projects inside the image with depth at all four
// of its bilinear samples. Written without early exits (every lookup happens at a clamped, always readable pixel)
// so that CPU loops over a row vectorise; invalid pixels give zeros.
SLAMPERF_FN float4 dna_residualPixel(SLAMPERF_GLOBAL const float* refIntensity, SLAMPERF_GLOBAL const float* refDepth,
                                     SLAMPERF_GLOBAL const float* refGradient,
                                     SLAMPERF_GLOBAL const float* intensity, SLAMPERF_GLOBAL const float* depth,
                                     SLAMPERF_GLOBAL const float* gradient, int width, int height, int x, int y,
                                     DnaCamera k, DnaWarp T, DnaUncertainty u, SLAMPERF_GLOBAL float* jacobian,
                                     int stride) {
  const int i = x + width * y;
  const float z1 = refDepth[i];
  const float px = ((float)x - k.cx) * (1.0f / k.fx) * z1, py = ((float)y - k.cy) * (1.0f / k.fy) * z1;
  const float qx = (T.r[0] * px + T.r[1] * py) + T.r[2] * z1 + T.t[0];
  const float qy = (T.r[3] * px + T.r[4] * py) + T.r[5] * z1 + T.t[1];
  const float qz = (T.r[6] * px + T.r[7] * py) + T.r[8] * z1 + T.t[2];
  // Clamped, so that every intermediate of an invalid pixel stays finite and its zeroing below (a
  // multiplication by 0) gives zeros.
  const float invZ = 1.0f / dna_atLeast(qz, DNA_MIN_WARPED_DEPTH);
  const float fxz = k.fx * invZ, fyz = k.fy * invZ;
  const float u0 = fxz * qx + k.cx, v0 = fyz * qy + k.cy;
  const float maxU = (float)(width - 2), maxV = (float)(height - 2);
  const int inside = (z1 > 0) & (qz > DNA_MIN_WARPED_DEPTH) & (u0 >= 0) & (v0 >= 0) & (u0 < maxU + 1) & (v0 < maxV + 1);
  // Bilinear samples around x' (clamped: read whether inside or not, used only when inside).
  const float cu = dna_clamp(u0, 0.0f, maxU), cv = dna_clamp(v0, 0.0f, maxV);
  const int x0 = (int)cu, y0 = (int)cv;
  const float ax = dna_clamp(u0 - (float)x0, 0.0f, 1.0f), ay = dna_clamp(v0 - (float)y0, 0.0f, 1.0f);
  const int j = x0 + width * y0;
  const float z00 = depth[j], z10 = depth[j + 1], z01 = depth[j + width], z11 = depth[j + width + 1];
  const float valid = (float)(inside & (z00 > 0) & (z10 > 0) & (z01 > 0) & (z11 > 0));
  const float i2 = dna_bilinearAt(intensity, j, width, ax, ay);
  const float z2 = dna_bilinear(z00, z10, z01, z11, ax, ay);
  const int pixels = width * height;
  const float gix = dna_bilinearAt(gradient, j, width, ax, ay);
  const float giy = dna_bilinearAt(gradient + pixels, j, width, ax, ay);
  const float gzx = dna_bilinearDx(z00, z10, z01, z11, ay), gzy = dna_bilinearDy(z00, z10, z01, z11, ax);
  const int nearest = (int)(cu + 0.5f) + width * (int)(cv + 0.5f);

  // d r_I / d q = grad I2 . d pi / d q, d pi / d q = [fx/qz 0 -fx qx/qz^2; 0 fy/qz -fy qy/qz^2];
  // d r_Z / d q the same with grad Z2, minus d q_z / d q = (0, 0, 1). Multiplied by `valid`, so that
  // an invalid pixel's rows are zeros.
  const float aix = valid * (gix * fxz), aiy = valid * (giy * fyz);
  const float azx = valid * (gzx * fxz), azy = valid * (gzy * fyz);
  const float wx = valid * qx, wy = valid * qy, wz = valid * qz;
  dna_jacobianRow(aix, aiy, -(aix * qx + aiy * qy) * invZ, wx, wy, wz, jacobian, stride);
  dna_jacobianRow(azx, azy, -(azx * qx + azy * qy) * invZ - valid, wx, wy, wz, jacobian + 6 * stride, stride);
  const float s = dna_geometricScale(u, z1, refGradient[2 * pixels + i], z2, gradient[2 * pixels + nearest]);
  return make_float4(valid * (i2 - refIntensity[i]), valid * (z2 - qz), valid * s, valid);
}

// The Jacobian whose entry k is at jacobian[k * stride] (as dna_residualPixel writes it).
SLAMPERF_FN DnaJacobian dna_loadJacobian(SLAMPERF_GLOBAL const float* jacobian, int stride) {
  DnaJacobian J;
  SLAMPERF_UNROLL_LOOP
  for (int k = 0; k < 6; ++k) {
    J.i[k] = jacobian[k * stride];
    J.z[k] = jacobian[(6 + k) * stride];
  }
  return J;
}

// ---- weights and scale ----

// e = M^T (r_I, s r_Z): the whitened residual of a residual pixel.
SLAMPERF_FN float2 dna_whitened(float4 r, DnaWhitening m) {
  const float rz = r.z * r.y;
  return make_float2(m.m11 * r.x + m.m21 * rz, m.m22 * rz);
}

// The bivariate Student-t weight (nu + 2) / (nu + |e|^2), the fixed point of its maximum-likelihood
// equations (Kerl et al. 2013); 1 without robust weights (nu <= 0).
SLAMPERF_FN float dna_studentTWeight(float squaredNorm, float nu) {
  return nu > 0 ? (nu + 2.0f) / (nu + squaredNorm) : 1.0f;
}

// A residual pixel's robust weight w_x under Sigma (0 where invalid).
SLAMPERF_FN float dna_weightPixel(float4 r, DnaWhitening m) {
  const float2 e = dna_whitened(r, m);
  return r.w > 0 ? dna_studentTWeight(e.x * e.x + e.y * e.y, m.nu) : 0.0f;
}

// One pixel's terms of the covariance update Sigma' = sum_x w_x r~ r~^T / n, w_x under the current
// Sigma (the iteratively re-weighted estimate of the t-distribution's scale matrix; with nu <= 0 it
// is the sample covariance, in one pass): (w r_I^2, w r_I r~_Z, w r~_Z^2, valid).
SLAMPERF_FN float4 dna_scaleTerms(float4 r, DnaWhitening m) {
  const float w = dna_weightPixel(r, m);
  const float rz = r.z * r.y;
  return make_float4(w * r.x * r.x, w * r.x * rz, w * rz * rz, r.w);
}

// ---- normal equations ----

// One pixel's terms of the normal equations (see DNA_NORMAL_TERMS) with weight w: term k in
// out[k * stride] (a CPU loop puts a block of pixels' terms side by side, one SIMD lane each).
SLAMPERF_FN void dna_normalTerms(float4 r, DnaJacobian J, float w, DnaWhitening m, float* out, int stride) {
  float e1[6], e2[6], we1[6], we2[6];
  SLAMPERF_UNROLL_LOOP
  for (int a = 0; a < 6; ++a) {
    const float sz = r.z * J.z[a];
    e1[a] = m.m11 * J.i[a] + m.m21 * sz;
    e2[a] = m.m22 * sz;
    we1[a] = w * e1[a];
    we2[a] = w * e2[a];
  }
  const float2 e = dna_whitened(r, m);
  int n = 0;
  SLAMPERF_UNROLL_LOOP
  for (int a = 0; a < 6; ++a)
    SLAMPERF_UNROLL_LOOP
    for (int b = a; b < 6; ++b, ++n) out[n * stride] = we1[a] * e1[b] + we2[a] * e2[b];
  SLAMPERF_UNROLL_LOOP
  for (int a = 0; a < 6; ++a) out[(DNA_NORMAL_RHS + a) * stride] = we1[a] * e.x + we2[a] * e.y;
  out[DNA_NORMAL_ERROR * stride] = w * (e.x * e.x + e.y * e.y);
  out[DNA_NORMAL_VALID * stride] = r.w;
  out[DNA_NORMAL_PHOTOMETRIC * stride] = r.w * (r.x * r.x);
}

SLAMPERF_NAMESPACE_END

#endif  // SLAMPERF_DNASLAM_MATH_H
