cmake_minimum_required(VERSION 3.18)
project(mocaptensor VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MCT_BUILD_TESTS "Build the C tests (ctest)" ON)
option(MCT_BUILD_BENCHMARKS "Build the C benchmarks" ON)
option(MCT_BUILD_PYTHON "Build the pybind11 extension mocaptensor._core" OFF)

find_package(OpenCL REQUIRED)
find_package(PkgConfig REQUIRED)
# CMake has no FindLAPACKE; Debian's lapacke.pc pulls in the LAPACK that
# update-alternatives selects (OpenBLAS here). cblas comes from OpenBLAS.
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
find_package(Threads REQUIRED)

# ---- kernel sources embedded at build time -------------------------------
set(MCT_KERNELS common unfold contract candidates)
set(MCT_KERNEL_FILES)
foreach(k ${MCT_KERNELS})
  list(APPEND MCT_KERNEL_FILES ${CMAKE_CURRENT_SOURCE_DIR}/kernels/${k}.cl)
endforeach()
set(MCT_EMBED_C ${CMAKE_CURRENT_BINARY_DIR}/kernels_embedded.c)
string(REPLACE ";" "," MCT_KERNEL_NAMES "${MCT_KERNELS}")
add_custom_command(
  OUTPUT ${MCT_EMBED_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${MCT_EMBED_C} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/kernels
          -DNAMES=${MCT_KERNEL_NAMES} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${MCT_KERNEL_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernel sources")

set(MCT_SOURCES lib/status.c lib/kernels.c lib/context.c lib/tensor.c lib/linalg.c lib/secular.c
                lib/parallel.c lib/hosvd.c lib/database.c lib/recognize.c lib/recognize_fast.c
                lib/recognize_batch.c lib/multilinear.c lib/nearest.c lib/loso.c ${MCT_EMBED_C})

add_library(mct_objects OBJECT ${MCT_SOURCES})
target_include_directories(mct_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib)
target_compile_definitions(mct_objects PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(mct_objects PUBLIC OpenCL::OpenCL PkgConfig::LAPACKE PkgConfig::OPENBLAS
                                         Threads::Threads m)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mct_objects PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
endif()

add_library(mocaptensor SHARED $<TARGET_OBJECTS:mct_objects>)
add_library(mocaptensor_static STATIC $<TARGET_OBJECTS:mct_objects>)
foreach(t mocaptensor mocaptensor_static)
  target_include_directories(${t} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib)
  target_link_libraries(${t} PUBLIC OpenCL::OpenCL PkgConfig::LAPACKE PkgConfig::OPENBLAS
                                    Threads::Threads m)
endforeach()
set_target_properties(mocaptensor_static PROPERTIES OUTPUT_NAME mocaptensor)
set_target_properties(mocaptensor PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)

if(MCT_BUILD_TESTS AND NOT MCT_BUILD_PYTHON)
  enable_testing()
  add_subdirectory(tests/c)
endif()
if(MCT_BUILD_BENCHMARKS AND NOT MCT_BUILD_PYTHON)
  add_subdirectory(benchmarks)
endif()
if(MCT_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
