# `bench`: Google Benchmark executable. Run it, it is not part of the tests:
#   ./build/bench/bench --benchmark_counters_tabular=true
add_executable(bench lbs_bench.cc)
target_link_libraries(bench PRIVATE skinfit_model benchmark::benchmark)
