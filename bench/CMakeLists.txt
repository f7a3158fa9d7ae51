# bench: the benchmark programs the bench/ scripts run (not tests). bench/continuum-heap runs
# gp_bench_continuum_heap (the continuum core's steady heap solve).
add_executable(gp_bench_continuum_heap continuum/bench_continuum_heap.c)
target_link_libraries(gp_bench_continuum_heap PRIVATE gp_continuum gp_warnings)
set_target_properties(gp_bench_continuum_heap PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                      ${PROJECT_BINARY_DIR}/bench)
