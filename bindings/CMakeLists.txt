# The pybind11 extension mocaptensor._core (built when MCT_BUILD_PYTHON=ON, e.g. by
# `pip install .` through scikit-build-core). It only marshals: core.cpp is the module
# definition, marshal.hpp its helpers (shapes, ints, contexts, errors); the work is in
# mocaptensor_static.
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_core MODULE core.cpp marshal.hpp)
target_link_libraries(_core PRIVATE mocaptensor_static)
# The archive's public mct_* functions stay inside the module: it exports PyInit__core only, so
# it cannot clash with a libmocaptensor.so loaded in the same process.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(_core PRIVATE "LINKER:--exclude-libs,ALL")
endif()
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_core PRIVATE -Wall -Wextra)
endif()

install(TARGETS _core DESTINATION mocaptensor)
