cmake_minimum_required(VERSION 3.18)
project(mocaptensor VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Top level, or pulled in by a parent project's add_subdirectory (which then gets the library and
# the aliases mocaptensor::mocaptensor, mocaptensor::mocaptensor_static, without our tests).
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(MCT_TOP_LEVEL ON)
else()
  set(MCT_TOP_LEVEL OFF)
endif()
if(MCT_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MCT_BUILD_TESTS "Build the C tests (ctest)" ${MCT_TOP_LEVEL})
option(MCT_BUILD_BENCHMARKS "Build the C benchmarks" ${MCT_TOP_LEVEL})
option(MCT_BUILD_PYTHON "Build the pybind11 extension mocaptensor._core" OFF)
# AddressSanitizer + UndefinedBehaviorSanitizer on everything built here (scripts/test.sh builds
# build/c-asan with it; tests/c/*.supp hold the PoCL and LLVM frames it must not report).
option(MCT_SANITIZE "Build with -fsanitize=address,undefined (the C tests' sanitizer run)" OFF)
if(MCT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# The wheel (MCT_BUILD_PYTHON) installs only the extension, never the C library.
if(MCT_TOP_LEVEL AND NOT MCT_BUILD_PYTHON)
  set(MCT_INSTALL_DEFAULT ON)
else()
  set(MCT_INSTALL_DEFAULT OFF)
endif()
option(MCT_INSTALL "Install the C library, its header, CMake package and pkg-config file"
       ${MCT_INSTALL_DEFAULT})
include(GNUInstallDirs)

find_package(OpenCL REQUIRED)
find_package(PkgConfig REQUIRED)
# CMake has no FindLAPACKE; Debian's lapacke.pc pulls in the LAPACK that
# update-alternatives selects (OpenBLAS here). cblas comes from OpenBLAS.
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
find_package(Threads REQUIRED)

# ---- kernel sources embedded at build time -------------------------------
set(MCT_KERNELS common unfold contract candidates secular)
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
                lib/small_eigen.c lib/small_gemm.c lib/parallel.c lib/headroom.c lib/hosvd.c lib/hosvd_host.c
                lib/hosvd_tall.c
                lib/database.c lib/recognize.c lib/recognize_fast.c lib/recognize_batch.c
                lib/recognize_cauchy.c lib/multilinear.c lib/nearest.c lib/loso.c lib/secular_cl.c
                ${MCT_EMBED_C})

# Compiled once, hidden by default: only the declarations marked MCT_API in mocaptensor.h are
# exported from the shared library. The static library keeps every object's symbols (the
# C tests and benchmarks use lib/internal.h through it).
add_library(mct_objects OBJECT ${MCT_SOURCES})
target_include_directories(mct_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib)
target_compile_definitions(mct_objects PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(mct_objects PUBLIC OpenCL::OpenCL PkgConfig::LAPACKE PkgConfig::OPENBLAS
                                         Threads::Threads m)
set_target_properties(mct_objects PROPERTIES C_VISIBILITY_PRESET hidden)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(mct_objects PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
endif()
if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
  # Hidden functions get inlined into their callers, and GCC 12 then reports a, i, b of
  # tensor.c's check_mode_args callers as maybe uninitialized: false (they are set on every
  # path that reads them). To drop once tensor.c initializes them.
  set_source_files_properties(lib/tensor.c PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # lib/secular.c: its loops over the roots' lanes call sqrt, which without errno to set (the
  # library reads none of libm's) is one instruction, so that they vectorize; no FMA
  # contraction, so that a root's arithmetic is the same in its vectorized and scalar loops
  # and in every clone (the same bits on every x86-64 CPU). GCC under -std=c11 (C_EXTENSIONS
  # OFF above) does not contract anyway; the flag says so for Clang, whose default does.
  set_source_files_properties(lib/secular.c PROPERTIES COMPILE_OPTIONS
                              "-fno-math-errno;-ffp-contract=off")
endif()

# The dependencies are PRIVATE: the public header has no OpenCL or LAPACK type, so users of the
# shared library need none of them; the static library's export still lists them to link
# ($<LINK_ONLY:...>), and mocaptensorConfig.cmake finds them again for it.
add_library(mocaptensor SHARED $<TARGET_OBJECTS:mct_objects>)
add_library(mocaptensor_static STATIC $<TARGET_OBJECTS:mct_objects>)
foreach(t mocaptensor mocaptensor_static)
  target_include_directories(${t} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/lib>
                                         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${t} PRIVATE OpenCL::OpenCL PkgConfig::LAPACKE PkgConfig::OPENBLAS
                                     Threads::Threads m)
  add_library(mocaptensor::${t} ALIAS ${t})
endforeach()
set_target_properties(mocaptensor_static PROPERTIES OUTPUT_NAME mocaptensor)
# A version script made from the MCT_API declarations of mocaptensor.h keeps every other symbol
# local, also those that -fvisibility=hidden does not hide (GCC leaves target_clones' ifunc
# mct_rank1_svd_ex global).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_SYSTEM_NAME MATCHES "Linux|BSD")
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/lib/mocaptensor.h MCT_HEADER)
  string(REGEX MATCHALL "\nMCT_API [^(;]*[ *]mct_[a-z0-9_]+[(]" MCT_API_DECLS "${MCT_HEADER}")
  set(MCT_MAP "{\n  global:\n")
  foreach(decl ${MCT_API_DECLS})
    string(REGEX MATCH "mct_[a-z0-9_]+[(]$" name "${decl}")
    string(REPLACE "(" "" name "${name}")
    string(APPEND MCT_MAP "    ${name};\n")
  endforeach()
  string(APPEND MCT_MAP "  local:\n    *;\n};\n")
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/mocaptensor.map CONTENT "${MCT_MAP}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
               ${CMAKE_CURRENT_SOURCE_DIR}/lib/mocaptensor.h)
  target_link_options(mocaptensor PRIVATE
                      "LINKER:--version-script=${CMAKE_CURRENT_BINARY_DIR}/mocaptensor.map")
  set_target_properties(mocaptensor PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/mocaptensor.map)
endif()
# While the major version is 0 a minor release may change the ABI (the option structs are
# returned by value), so the soname carries the minor: libmocaptensor.so.0.1.
set_target_properties(mocaptensor PROPERTIES VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

if(MCT_INSTALL)
  include(cmake/install.cmake)
endif()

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
