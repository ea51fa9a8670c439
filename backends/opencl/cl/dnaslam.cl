// The DNA-SLAM kernels in OpenCL C: built after kernels/common/portable.h, kernels/dnaslam/math.h
// (embedded as "common/portable.h" and "dnaslam/math.h") and reduce.cl, whose dna_* functions
// compute every pixel. This file holds only what OpenCL adds: each kernel's index, loads and stores around one
// call of math.h, and the work-group reductions of scale and normalEquations.
//
// Images are dense (row stride = width). Per-pixel kernels run one work-item per pixel over a 2D
// range rounded up to whole work-groups, so items outside the image return at once.
#pragma OPENCL FP_CONTRACT OFF

// ---- per-pixel kernels ----

kernel void preprocess(global float* restrict intensity, global float* restrict depth,
                       global const uchar* restrict rgb, global const ushort* restrict depthMm, int width,
                       int height, float minDepth, float maxDepth) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int i = x + width * y;
  intensity[i] = dna_intensity(rgb, i);
  depth[i] = dna_depthMetres(depthMm, i, minDepth, maxDepth);
}

// (width, height): the coarser level's size; inWidth: the finer level's width.
kernel void pyramid(global float* restrict intensity, global float* restrict depth,
                    global const float* restrict intensityIn, global const float* restrict depthIn, int width,
                    int height, int inWidth) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  intensity[x + width * y] = dna_downsampleIntensity(intensityIn, inWidth, x, y);
  depth[x + width * y] = dna_downsampleDepth(depthIn, inWidth, x, y);
}

// gradient: DNA_GRADIENT_PLANES planes of width x height (math.h).
kernel void gradients(global float* restrict gradient, global const float* restrict intensity,
                      global const float* restrict depth, int width, int height) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  dna_storeGradient(gradient, width * height, x + width * y, dna_gradientPixel(intensity, width, height, x, y),
                    dna_depthBreakPixel(depth, width, height, x, y));
}

// jacobian: DNA_JACOBIAN_PLANES planes, the gradients DNA_GRADIENT_PLANES, of width x height.
kernel void residuals(global float4* restrict residual, global float* restrict jacobian,
                      global const float* restrict refIntensity, global const float* restrict refDepth,
                      global const float* restrict refGradient, global const float* restrict intensity,
                      global const float* restrict depth, global const float* restrict gradient, int width,
                      int height, DnaCamera camera, DnaWarp warp, DnaUncertainty uncertainty) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int i = x + width * y;
  residual[i] = dna_residualPixel(refIntensity, refDepth, refGradient, intensity, depth, gradient, width, height, x,
                                  y, camera, warp, uncertainty, jacobian + i, width * height);
}

kernel void weights(global float* restrict weight, global const float4* restrict residual, int width, int height,
                    DnaWhitening whitening) {
  const int x = get_global_id(0), y = get_global_id(1);
  if (x >= width || y >= height) return;
  weight[x + width * y] = dna_weightPixel(residual[x + width * y], whitening);
}

// ---- reductions ----
//
// A 1D range of work-groups, each of a power of two items; item g of the range adds pixels g,
// g + range, g + 2 range, ... (neighbouring items read neighbouring pixels), then reduce.cl's
// groupSums adds the group's items' sums and writes them to partials[group * terms + k]. The
// host adds the groups' partials in group order.

#define DNA_SCALE_TERMS 4

// dna_scaleTerms over `count` residual pixels: (w r_I^2, w r_I r~_Z, w r~_Z^2, valid) per group.
kernel void scale(global Sum* restrict partials, global const float4* restrict residual, uint count,
                  DnaWhitening whitening, local Sum* scratch) {
  Sum sums[DNA_SCALE_TERMS] = {0, 0, 0, 0};
  for (uint i = get_global_id(0); i < count; i += get_global_size(0)) {
    const float4 t = dna_scaleTerms(residual[i], whitening);
    sums[0] += t.x;
    sums[1] += t.y;
    sums[2] += t.z;
    sums[3] += t.w;
  }
  groupSums(sums, DNA_SCALE_TERMS, scratch, partials);
}

// dna_normalTerms over `count` pixels (jacobian: DNA_JACOBIAN_PLANES planes of count): DNA_NORMAL_TERMS
// sums per group.
kernel void normalEquations(global Sum* restrict partials, global const float4* restrict residual,
                            global const float* restrict jacobian, global const float* restrict weight,
                            uint count, DnaWhitening whitening, local Sum* scratch) {
  Sum sums[DNA_NORMAL_TERMS];
  for (int k = 0; k < DNA_NORMAL_TERMS; ++k) sums[k] = 0;
  for (uint i = get_global_id(0); i < count; i += get_global_size(0)) {
    float terms[DNA_NORMAL_TERMS];
    dna_normalTerms(residual[i], dna_loadJacobian(jacobian + i, (int)count), weight[i], whitening, terms, 1);
    for (int k = 0; k < DNA_NORMAL_TERMS; ++k) sums[k] += terms[k];
  }
  groupSums(sums, DNA_NORMAL_TERMS, scratch, partials);
}
