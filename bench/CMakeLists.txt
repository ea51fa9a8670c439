# Peer programs: other projects' implementations run over slamperf's datasets, writing run folders
# that `slamperf report` and `slamperf eval` read. Built with or without the benchmarks.
if(SLAMPERF_HAVE_OPENCV_RGBD)
  add_executable(slamperf_opencv_odometry opencv_odometry.cpp)
  target_link_libraries(slamperf_opencv_odometry PRIVATE slamperf_harness ${SLAMPERF_OPENCV_RGBD_LIBS})
endif()

if(SLAMPERF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB SLAMPERF_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
  add_executable(slamperf_bench ${SLAMPERF_BENCH_SOURCES})
  target_link_libraries(slamperf_bench PRIVATE slamperf_testing benchmark::benchmark benchmark::benchmark_main)
endif()
