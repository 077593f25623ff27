set(MCT_C_TESTS context tensor hosvd recognize errors secular multilinear nearest loso sizes
    recognize_large secular_cl)
set(MCT_TEST_ENV "POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache")
if(MCT_SANITIZE) # the suppressions name PoCL and LLVM frames only (the reasons are in the files)
  set(MCT_SUPP ${CMAKE_CURRENT_SOURCE_DIR})
  list(APPEND MCT_TEST_ENV
       "ASAN_OPTIONS=suppressions=${MCT_SUPP}/asan.supp:detect_leaks=1:abort_on_error=0"
       "LSAN_OPTIONS=suppressions=${MCT_SUPP}/lsan.supp:print_suppressions=0"
       "UBSAN_OPTIONS=suppressions=${MCT_SUPP}/ubsan.supp:print_stacktrace=1:halt_on_error=1")
endif()
foreach(t ${MCT_C_TESTS})
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE mocaptensor_static)
  target_compile_definitions(test_${t} PRIVATE MCT_SOURCE_KERNELS="${PROJECT_SOURCE_DIR}/kernels")
  add_test(NAME c_${t} COMMAND test_${t})
  set_tests_properties(c_${t} PROPERTIES ENVIRONMENT "${MCT_TEST_ENV}")
endforeach()
# exits 77 (skipped) if the recognizer's product site does not reach the multipole product
set_tests_properties(c_recognize_large PROPERTIES SKIP_RETURN_CODE 77)

# Error paths leave no leak: the tests that include error paths run under valgrind too, when
# it is installed: test_errors (tensor, HOSVD, recognizer) and the methods' tests
# (lib/multilinear.c, nearest.c, loso.c; together about 35 s under valgrind).
find_program(VALGRIND valgrind)
if(VALGRIND AND NOT MCT_SANITIZE) # valgrind cannot run a sanitized binary
  foreach(t errors multilinear nearest loso)
    add_test(NAME c_${t}_valgrind
             COMMAND ${VALGRIND} --quiet --leak-check=full --errors-for-leak-kinds=definite,indirect
                     --error-exitcode=3 --suppressions=${CMAKE_CURRENT_SOURCE_DIR}/valgrind.supp
                     $<TARGET_FILE:test_${t}>)
    set_tests_properties(c_${t}_valgrind PROPERTIES
      ENVIRONMENT "POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache;OPENBLAS_NUM_THREADS=1"
      TIMEOUT 600)
  endforeach()
endif()

# The README's C example, extracted at configure time, compiled and run.
file(READ ${PROJECT_SOURCE_DIR}/README.md MCT_README)
string(FIND "${MCT_README}" "```c\n" MCT_C_START)
if(MCT_C_START LESS 0)
  message(FATAL_ERROR "README.md has no ```c example")
endif()
math(EXPR MCT_C_START "${MCT_C_START} + 5")
string(SUBSTRING "${MCT_README}" ${MCT_C_START} -1 MCT_C_REST)
string(FIND "${MCT_C_REST}" "\n```" MCT_C_LEN)
string(SUBSTRING "${MCT_C_REST}" 0 ${MCT_C_LEN} MCT_C_EXAMPLE)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/readme_example.c "${MCT_C_EXAMPLE}\n")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md)
add_executable(readme_example ${CMAKE_CURRENT_BINARY_DIR}/readme_example.c)
# The shared library brings its own dependencies; m is for the example's own sin().
target_link_libraries(readme_example PRIVATE mocaptensor m)
add_test(NAME c_readme_example COMMAND readme_example)
set_tests_properties(c_readme_example PROPERTIES ENVIRONMENT "${MCT_TEST_ENV}")

# The installed library, as its users see it: `cmake --install` of this build into a fresh
# prefix (test c_install, run once: the fixture mct_installed), then the README example built
# against that prefix by find_package(mocaptensor) + mocaptensor::mocaptensor (and _static),
# and by pkg-config (tests/consumer/consumer.cmake does each step).
if(MCT_INSTALL)
  set(MCT_CONSUMER ${CMAKE_COMMAND} -DPREFIX=${CMAKE_BINARY_DIR}/install-test
                   -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DCONFIG=$<CONFIG>
                   -DEXAMPLE=${CMAKE_CURRENT_BINARY_DIR}/readme_example.c -DCC=${CMAKE_C_COMPILER})
  set(MCT_CONSUMER_SCRIPT -P ${PROJECT_SOURCE_DIR}/tests/consumer/consumer.cmake)
  add_test(NAME c_install COMMAND ${MCT_CONSUMER} -DMODE=install -DBUILD_DIR=${CMAKE_BINARY_DIR}
                                  ${MCT_CONSUMER_SCRIPT})
  add_test(NAME c_consumer_find_package
           COMMAND ${MCT_CONSUMER} -DMODE=find_package "-DGENERATOR=${CMAKE_GENERATOR}"
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-find-package ${MCT_CONSUMER_SCRIPT})
  add_test(NAME c_consumer_pkg_config
           COMMAND ${MCT_CONSUMER} -DMODE=pkg_config -DPKG_CONFIG=${PKG_CONFIG_EXECUTABLE}
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-pkg-config ${MCT_CONSUMER_SCRIPT})
  set_tests_properties(c_install PROPERTIES FIXTURES_SETUP mct_installed)
  set_tests_properties(c_consumer_find_package c_consumer_pkg_config PROPERTIES
    FIXTURES_REQUIRED mct_installed
    ENVIRONMENT "POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache")
endif()
