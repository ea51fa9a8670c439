# The OpenCL backend (included by backends/CMakeLists.txt when OpenCL's headers and loader were
# found): host glue, and the OpenCL C sources embedded into the library at build time. Editing one
# regenerates the embedded copy and relinks; SLAMPERF_OPENCL_SOURCES=<folder>[:<folder>...] makes
# a binary read the files from folders instead, for kernel development without rebuilding.

# The embedded sources, each under the name programSources() finds it by (and, with
# SLAMPERF_OPENCL_SOURCES, the path it is read from below each of its folders): the files of cl/
# by their file name, and the per-element math that OpenCL shares with the other backends
# (kernels/, the dialect of kernels/common/portable.h) by its path relative to kernels/.
set(SLAMPERF_OPENCL_CL_FILES common.cl reduce.cl kfusion.cl dnaslam.cl pfslam.cl)
set(SLAMPERF_OPENCL_KERNEL_HEADERS common/portable.h common/philox.h dnaslam/math.h pfslam/math.h)

set(_slamperf_cl_names "")
set(_slamperf_cl_paths "")
foreach(_name IN LISTS SLAMPERF_OPENCL_CL_FILES)
  list(APPEND _slamperf_cl_names ${_name})
  list(APPEND _slamperf_cl_paths ${CMAKE_CURRENT_LIST_DIR}/cl/${_name})
endforeach()
foreach(_name IN LISTS SLAMPERF_OPENCL_KERNEL_HEADERS)
  list(APPEND _slamperf_cl_names ${_name})
  list(APPEND _slamperf_cl_paths ${PROJECT_SOURCE_DIR}/kernels/${_name})
endforeach()
string(REPLACE ";" "," _slamperf_cl_name_arg "${_slamperf_cl_names}")
string(REPLACE ";" "," _slamperf_cl_path_arg "${_slamperf_cl_paths}")
set(_slamperf_cl_embedded ${CMAKE_CURRENT_BINARY_DIR}/opencl/embedded_sources.cpp)
add_custom_command(
  OUTPUT ${_slamperf_cl_embedded}
  COMMAND ${CMAKE_COMMAND} -DNAMES=${_slamperf_cl_name_arg} -DPATHS=${_slamperf_cl_path_arg}
          -DOUTPUT=${_slamperf_cl_embedded} -P ${CMAKE_CURRENT_LIST_DIR}/embed_sources.cmake
  DEPENDS ${_slamperf_cl_paths} ${CMAKE_CURRENT_LIST_DIR}/embed_sources.cmake
  COMMENT "Embedding OpenCL sources: ${_slamperf_cl_name_arg}"
  VERBATIM)

add_library(slamperf_backend_opencl STATIC opencl/runtime.cpp opencl/kfusion.cpp opencl/dnaslam.cpp opencl/pfslam.cpp
                                           ${_slamperf_cl_embedded})
target_include_directories(slamperf_backend_opencl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slamperf_backend_opencl PUBLIC slamperf_kernels OpenCL::OpenCL PRIVATE fmt::fmt)
# The 1.2 API (clCreateCommandQueue) without deprecation warnings; NVIDIA's driver offers 3.0
# with 1.2's feature set, PoCL 3.x the same, so nothing newer is used.
target_compile_definitions(slamperf_backend_opencl PRIVATE CL_TARGET_OPENCL_VERSION=120
                           INTERFACE SLAMPERF_HAVE_OPENCL=1)
