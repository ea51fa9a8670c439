# What tests/ and bench/ share, header-only. The set-agnostic headers know no kernel set: random.h
# (seeds, distributions, random depth and poses), camera.h, scene.h (analytic scenes rendered to
# depth), backends.h (which backends to run), device_buffers.h (uploads, poisoned outputs), and,
# for GoogleTest targets, which link GTest themselves, compare.h and fixtures.h. Each kernel set
# adds its own inputs on top of them as <set>_inputs.h (host-side; dnaslam_device_inputs.h makes the
# benchmarks' inputs on a backend).
add_library(slamperf_testing INTERFACE)
target_include_directories(slamperf_testing INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(slamperf_testing INTERFACE slamperf_harness Eigen3::Eigen fmt::fmt)
