# The kernel sets' descriptors: how the harness runs each set. They are part of the harness
# library (they use its datasets and reports; the harness finds them through sets/sets.cpp).
file(GLOB SLAMPERF_SET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
target_sources(slamperf_harness PRIVATE ${SLAMPERF_SET_SOURCES})
