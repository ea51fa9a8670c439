# The slamperf program: everything but main() is a library, so tests can drive it.
file(GLOB SLAMPERF_HARNESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/datasets/*.cpp)
list(REMOVE_ITEM SLAMPERF_HARNESS_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(slamperf_harness STATIC ${SLAMPERF_HARNESS_SOURCES})
find_package(ZLIB REQUIRED)  # CARMEN logs, plain or gzip (datasets/carmen.cpp); tests write gzip with it
target_include_directories(slamperf_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(slamperf_harness PUBLIC slamperf_backends slamperf_kernels yaml-cpp nlohmann_json::nlohmann_json
                      fmt::fmt CLI11::CLI11 Threads::Threads PNG::PNG ZLIB::ZLIB)
target_compile_definitions(slamperf_harness PUBLIC
  SLAMPERF_VERSION="${PROJECT_VERSION}"
  SLAMPERF_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  SLAMPERF_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
  SLAMPERF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(SLAMPERF_HAVE_OPENCV)
  target_link_libraries(slamperf_harness PUBLIC ${OpenCV_LIBS})
  target_include_directories(slamperf_harness PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_compile_definitions(slamperf_harness PUBLIC SLAMPERF_HAVE_OPENCV=1)
endif()
if(SLAMPERF_HAVE_GLFW)
  target_link_libraries(slamperf_harness PUBLIC glfw)
  target_compile_definitions(slamperf_harness PUBLIC SLAMPERF_HAVE_GLFW=1)
endif()

add_executable(slamperf main.cpp)
target_link_libraries(slamperf PRIVATE slamperf_harness)
