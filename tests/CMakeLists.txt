find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB SLAMPERF_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT SLAMPERF_HAVE_OPENCV_RGBD)
  list(REMOVE_ITEM SLAMPERF_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_opencv_odometry.cpp)
endif()
add_executable(slamperf_tests ${SLAMPERF_TEST_SOURCES})
target_link_libraries(slamperf_tests PRIVATE slamperf_testing GTest::gtest GTest::gtest_main)
target_compile_definitions(slamperf_tests PRIVATE SLAMPERF_BINARY="$<TARGET_FILE:slamperf>")
add_dependencies(slamperf_tests slamperf)
if(SLAMPERF_HAVE_OPENCV_RGBD)  # the peer program in bench/
  target_compile_definitions(slamperf_tests PRIVATE
                             SLAMPERF_OPENCV_ODOMETRY_BINARY="$<TARGET_FILE:slamperf_opencv_odometry>")
  add_dependencies(slamperf_tests slamperf_opencv_odometry)
endif()
# cuda/reduce.cuh at other value counts than KinectFusion's, run on the device (test_cuda_reduce.cpp).
if(TARGET slamperf_backend_cuda)
  target_sources(slamperf_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cuda_reduce_probe.cu)
  set_target_properties(slamperf_tests PROPERTIES CUDA_STANDARD 17 CUDA_STANDARD_REQUIRED ON
                                                  CUDA_RUNTIME_LIBRARY Shared)
endif()
# Tests of what the timers measure run alone: on a GPU that other test processes share, the driver
# time-slices the contexts, and an event on an idle stream is stamped when its context next runs
# (a 2 ms host wait between two events once read 1.35 ms under ctest -j16).
set(SLAMPERF_TIMING_TESTS "*Timing.*")
gtest_discover_tests(slamperf_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${SLAMPERF_TIMING_TESTS}"
                     PROPERTIES ENVIRONMENT "SLAMPERF_DATA=${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(slamperf_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${SLAMPERF_TIMING_TESTS}"
                     PROPERTIES ENVIRONMENT "SLAMPERF_DATA=${PROJECT_SOURCE_DIR}/../shared/data" RUN_SERIAL TRUE)
