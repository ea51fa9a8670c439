# The CUDA backend (included from backends/CMakeLists.txt when nvcc was found). Host code is C++
# (g++; only cuda/runtime.cpp includes the CUDA runtime's headers, see cuda/runtime.h); the kernels
# are CUDA, compiled by nvcc for CMAKE_CUDA_ARCHITECTURES (default 90, cmake/Optional.cmake). No
# Eigen or other host-only library in the .cu files.
#
# The kernels are compiled twice from one source per set (cuda/kernels.cuh for KinectFusion,
# cuda/dnaslam_kernels.cuh for DNA-SLAM): *_exact.cu with -fmad=false (every multiply and add
# rounded as written, as the CPU backends round when their compiler does not contract either) and
# *_fused.cu with nvcc's default FMA contraction. The particle filter's (cuda/pfslam_kernels.cuh)
# only exact: its motion and weight must give cpp's bits.
# The backend uses the exact ones unless asked for the fused ones (cuda::Options, or the run
# parameter cuda.fmad where the registry declares it); the benchmarks measure both.
add_library(slamperf_backend_cuda STATIC
  cuda/device.cpp
  cuda/dnaslam.cpp
  cuda/dnaslam_tracker.cpp
  cuda/icp.cpp
  cuda/kfusion.cpp
  cuda/pfslam.cpp
  cuda/runtime.cpp
  cuda/kernels_exact.cu
  cuda/kernels_fused.cu
  cuda/dnaslam_kernels_exact.cu
  cuda/dnaslam_kernels_fused.cu
  cuda/pfslam_kernels_exact.cu)
set_source_files_properties(cuda/kernels_exact.cu cuda/dnaslam_kernels_exact.cu cuda/pfslam_kernels_exact.cu
                            PROPERTIES COMPILE_OPTIONS "-fmad=false")
target_include_directories(slamperf_backend_cuda PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slamperf_backend_cuda PUBLIC slamperf_kernels CUDA::cudart)
# Consumers (tests, benchmarks) see SLAMPERF_HAVE_CUDA and may include cuda/kfusion.h, cuda/icp.h,
# cuda/dnaslam.h and cuda/pfslam.h.
string(REPLACE ";" "," SLAMPERF_CUDA_ARCHITECTURES_TEXT "${CMAKE_CUDA_ARCHITECTURES}")
target_compile_definitions(slamperf_backend_cuda
  PUBLIC SLAMPERF_HAVE_CUDA=1
  PRIVATE SLAMPERF_CUDA_ARCHITECTURES="${SLAMPERF_CUDA_ARCHITECTURES_TEXT}")
set_target_properties(slamperf_backend_cuda PROPERTIES
  CUDA_STANDARD 17
  CUDA_STANDARD_REQUIRED ON
  CUDA_RUNTIME_LIBRARY Shared)
# -lineinfo: compute-sanitizer and Nsight Compute point at source lines (no effect on the code).
target_compile_options(slamperf_backend_cuda PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-lineinfo>)
if(SLAMPERF_CUDA_VERBOSE)
  # Registers, shared memory, stack and spills of every kernel, at build time.
  target_compile_options(slamperf_backend_cuda PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-Xptxas=-v>)
endif()
