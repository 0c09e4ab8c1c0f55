# libFuzzer harnesses (clang): configure a separate tree with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DSKINFIT_FUZZ=ON
# and run, for example, ./build-fuzz/fuzz/bvh_fuzzer fuzz/corpus/bvh -max_total_time=60
foreach(name bvh obj manifest gltf npy batch fbx)
  add_executable(${name}_fuzzer ${name}_fuzzer.cc)
  target_link_libraries(${name}_fuzzer PRIVATE skinfit_io skinfit_model)
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
endforeach()

