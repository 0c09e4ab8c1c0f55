find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module; each test is registered with CTest.
function(skinfit_test name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE GTest::gtest_main skinfit_io skinfit_model)
  target_compile_definitions(${name} PRIVATE
    SKINFIT_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/fixtures"
    SKINFIT_BINARY="$<TARGET_FILE:skinfit>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120)
endfunction()

skinfit_test(model_test
  model/animation_test.cc
  model/dqs_test.cc
  model/lbs_test.cc
  model/pose_test.cc
  model/skin_weights_test.cc
  model/transform_test.cc)

skinfit_test(io_test
  io/bvh_reader_test.cc
  io/gltf_reader_test.cc
  io/gltf_writer_test.cc
  io/obj_io_test.cc
  io/reference_test.cc)

skinfit_test(cli_test cli/cli_test.cc)
add_dependencies(cli_test skinfit)
