find_package(benchmark REQUIRED)
file(GLOB SLAMPERF_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(slamperf_bench ${SLAMPERF_BENCH_SOURCES})
target_link_libraries(slamperf_bench PRIVATE slamperf_testing benchmark::benchmark benchmark::benchmark_main)
