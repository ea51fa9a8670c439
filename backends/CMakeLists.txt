# How kernels run: one library per backend, and the registry that picks one at run time (with
# each backend's registration, backends/<backend>/backend.cpp, built into every configuration).
add_library(slamperf_backend_cpp STATIC cpp/host_device.cpp cpp/kfusion.cpp cpp/dnaslam.cpp
            cpp/pfslam.cpp)
target_include_directories(slamperf_backend_cpp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slamperf_backend_cpp PUBLIC slamperf_kernels)

set(SLAMPERF_BACKEND_LIBS slamperf_backend_cpp)
set(SLAMPERF_BACKEND_DEFS "")
if(SLAMPERF_HAVE_OPENMP)
  add_library(slamperf_backend_openmp STATIC openmp/loop.cpp openmp/kfusion.cpp openmp/dnaslam.cpp
              openmp/pfslam.cpp)
  target_link_libraries(slamperf_backend_openmp PUBLIC slamperf_backend_cpp OpenMP::OpenMP_CXX)
  list(APPEND SLAMPERF_BACKEND_LIBS slamperf_backend_openmp)
  list(APPEND SLAMPERF_BACKEND_DEFS SLAMPERF_HAVE_OPENMP=1)
endif()

# The GPU backends keep their build rules in their folders; a folder without them is not built yet.
if(SLAMPERF_HAVE_OPENCL AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/opencl/opencl.cmake)
  include(opencl/opencl.cmake)  # defines slamperf_backend_opencl
  list(APPEND SLAMPERF_BACKEND_LIBS slamperf_backend_opencl)
  list(APPEND SLAMPERF_BACKEND_DEFS SLAMPERF_HAVE_OPENCL=1)
endif()
if(SLAMPERF_HAVE_CUDA AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cuda/cuda.cmake)
  include(cuda/cuda.cmake)  # defines slamperf_backend_cuda
  list(APPEND SLAMPERF_BACKEND_LIBS slamperf_backend_cuda)
  list(APPEND SLAMPERF_BACKEND_DEFS SLAMPERF_HAVE_CUDA=1)
endif()

add_library(slamperf_backends STATIC registry.cpp cpp/backend.cpp openmp/backend.cpp opencl/backend.cpp
            cuda/backend.cpp)
target_include_directories(slamperf_backends PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slamperf_backends PUBLIC ${SLAMPERF_BACKEND_LIBS})
target_compile_definitions(slamperf_backends PRIVATE ${SLAMPERF_BACKEND_DEFS})
