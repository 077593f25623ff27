# Benchmarks are programs, not tests: they print timings and ratios against peers.
add_executable(bench_kernels bench_kernels.c)
target_include_directories(bench_kernels PRIVATE ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(bench_kernels PRIVATE mocaptensor_static)
add_executable(bench_recognize bench_recognize.c)
target_link_libraries(bench_recognize PRIVATE mocaptensor_static)
add_executable(bench_large_k bench_large_k.c)
target_link_libraries(bench_large_k PRIVATE mocaptensor_static)
target_include_directories(bench_large_k PRIVATE ${PROJECT_SOURCE_DIR}/lib)
