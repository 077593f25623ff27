set(MCT_C_TESTS context tensor hosvd recognize errors)
foreach(t ${MCT_C_TESTS})
  add_executable(test_${t} test_${t}.c)
  target_link_libraries(test_${t} PRIVATE mocaptensor_static)
  target_compile_definitions(test_${t} PRIVATE MCT_SOURCE_KERNELS="${PROJECT_SOURCE_DIR}/kernels")
  add_test(NAME c_${t} COMMAND test_${t})
  set_tests_properties(c_${t} PROPERTIES ENVIRONMENT "POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache")
endforeach()

# Error paths leave no leak: test_errors under valgrind, when it is installed.
find_program(VALGRIND valgrind)
if(VALGRIND)
  add_test(NAME c_errors_valgrind
           COMMAND ${VALGRIND} --quiet --leak-check=full --errors-for-leak-kinds=definite,indirect
                   --error-exitcode=3 --suppressions=${CMAKE_CURRENT_SOURCE_DIR}/valgrind.supp
                   $<TARGET_FILE:test_errors>)
  set_tests_properties(c_errors_valgrind PROPERTIES
    ENVIRONMENT "POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache;OPENBLAS_NUM_THREADS=1"
    TIMEOUT 600)
endif()
