cmake_minimum_required(VERSION 3.22)
project(slamperf VERSION 0.1.0 LANGUAGES C CXX)

# Optional parts are AUTO by default: used when found, reported either way. ON makes a missing
# dependency an error; OFF leaves the part out.
set(SLAMPERF_WITH_OPENMP AUTO CACHE STRING "OpenMP backend (AUTO, ON, OFF)")
set(SLAMPERF_WITH_OPENCL AUTO CACHE STRING "OpenCL backend (AUTO, ON, OFF)")
set(SLAMPERF_WITH_CUDA AUTO CACHE STRING "CUDA backend (AUTO, ON, OFF)")
set(SLAMPERF_WITH_OPENCV AUTO CACHE STRING "OpenCV, for the RGB-D odometry peer in bench/ (AUTO, ON, OFF)")
option(SLAMPERF_OPENCV_IMAGE_IO "Read images through OpenCV (any format it decodes) instead of libpng (PNG only)" OFF)
set(SLAMPERF_WITH_GLFW AUTO CACHE STRING "GLFW live viewer (AUTO, ON, OFF)")
option(SLAMPERF_NATIVE "Compile host code for this machine's CPU (-march=native)" ON)
option(SLAMPERF_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SLAMPERF_BUILD_BENCH "Build the Google Benchmark targets" ON)
set(SLAMPERF_SANITIZE "" CACHE STRING "Sanitizers for host code, e.g. address,undefined")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/Optional.cmake)

add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wall> $<$<COMPILE_LANGUAGE:CXX>:-Wextra>)
# Exact IEEE arithmetic, operation by operation: no fused multiply-adds (GCC contracts by default
# in C++; the CUDA backend builds with --fmad=false and OpenCL sources turn FP_CONTRACT off), so a
# kernel gives the same bits on every backend and in every file. Without errno and trap semantics,
# which change no result, GCC can vectorise the kernels' loops (sqrtf, selects between floats).
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off> $<$<COMPILE_LANGUAGE:CXX>:-fno-math-errno>
                    $<$<COMPILE_LANGUAGE:CXX>:-fno-trapping-math> $<$<COMPILE_LANGUAGE:CXX>:-fopenmp-simd>)
# Eigen's fixed-size types (poses) sit in std containers and temporary buffers that only promise
# malloc's 16-byte alignment; with AVX-512 Eigen would otherwise assume 64.
add_compile_definitions(EIGEN_MAX_STATIC_ALIGN_BYTES=16)
if(SLAMPERF_NATIVE)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-march=native>)
endif()
if(SLAMPERF_SANITIZE)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=${SLAMPERF_SANITIZE}>
                      $<$<COMPILE_LANGUAGE:CXX>:-fno-omit-frame-pointer>
                      $<$<COMPILE_LANGUAGE:CXX>:-fno-sanitize-recover=all>)
  add_link_options(-fsanitize=${SLAMPERF_SANITIZE})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
endif()
find_package(Threads REQUIRED)

slamperf_optional(OPENMP "OpenMP backend" OpenMP COMPONENTS CXX)
slamperf_optional_opencv()
slamperf_optional(GLFW "GLFW viewer" glfw3)
find_package(PNG REQUIRED)
slamperf_optional_opencl()
slamperf_optional_cuda()

add_subdirectory(kernels)
add_subdirectory(backends)
add_subdirectory(harness)
add_subdirectory(sets)
add_subdirectory(testing)
if(SLAMPERF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(bench)  # the benchmarks with SLAMPERF_BUILD_BENCH; the peer programs when found

slamperf_report()
