# `bench`: Google Benchmark executable. Run it, it is not part of the tests:
#   ./build/bench/bench --benchmark_counters_tabular=true
#   ./build/bench/bench --scaling 2
add_executable(bench lbs_bench.cc weight_fit_bench.cc decompose_bench.cc helper_fit_bench.cc bind_bench.cc job_bench.cc html_bench.cc)
target_include_directories(bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench PRIVATE SKINFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench PRIVATE skinfit_cli skinfit_pipeline skinfit_io skinfit_solver skinfit_model benchmark::benchmark)
