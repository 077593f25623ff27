# A project that uses the installed library as its users do (test c_consumer_find_package):
#   cmake -S tests/consumer -B WORK -DCMAKE_PREFIX_PATH=PREFIX -DMCT_EXAMPLE=readme_example.c
# builds the README's C example twice, against the shared and the static library.
cmake_minimum_required(VERSION 3.18)
project(mocaptensor_consumer LANGUAGES C)

find_package(mocaptensor 0.1 CONFIG REQUIRED COMPONENTS static)
# The package must come from the prefix under test, not from the build tree or the system.
string(FIND "${mocaptensor_DIR}" "${MCT_EXPECT_PREFIX}/" at)
if(DEFINED MCT_EXPECT_PREFIX AND NOT at EQUAL 0)
  message(FATAL_ERROR "mocaptensor found in ${mocaptensor_DIR}, not under ${MCT_EXPECT_PREFIX}")
endif()

# The example calls sin() itself, hence m.
add_executable(readme_shared ${MCT_EXAMPLE})
target_link_libraries(readme_shared PRIVATE mocaptensor::mocaptensor m)
add_executable(readme_static ${MCT_EXAMPLE})
target_link_libraries(readme_static PRIVATE mocaptensor::mocaptensor_static m)
