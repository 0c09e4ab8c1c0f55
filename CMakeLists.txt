cmake_minimum_required(VERSION 3.20)
project(skinfit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SKINFIT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SKINFIT_BUILD_BENCH "Build the Google Benchmark executable" ON)
# Off by default: a binary built for this processor may not run on another
# (a render farm of mixed machines). On, fits run about 1.3x faster.
# A libFuzzer build (clang): the readers and the fuzz/ harnesses only, with
# AddressSanitizer and UBSan; with SKINFIT_SANITIZE too, the harnesses join
# the ASan tree's tests (one tree for both: .ci/run).
option(SKINFIT_FUZZ "Build the libFuzzer harnesses (clang)" OFF)
# AddressSanitizer + UBSan for everything (a second build tree for the tests).
option(SKINFIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SKINFIT_NATIVE "Optimize for the building machine's processor (-march=native)" OFF)
# The Python module (python/): on where Python 3 with its headers and
# pybind11 are found (Debian: python3-dev, pybind11-dev; numpy to use it).
option(SKINFIT_PYTHON "Build the Python module where Python 3 and pybind11 are found" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
if(NOT SKINFIT_FUZZ OR SKINFIT_SANITIZE)
  find_package(Ceres 2 REQUIRED)
endif()

if(SKINFIT_PYTHON AND NOT SKINFIT_SANITIZE AND NOT SKINFIT_FUZZ)
  # The system interpreter (the one Debian's numpy, pytest and Blender use),
  # not a pyenv or virtualenv one that happens to come first on PATH.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(SKINFIT_WITH_PYTHON ON)
    # The static libraries go into a shared module.
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  else()
    message(STATUS "Python 3 headers or pybind11 not found: the Python module is not built")
  endif()
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(SKINFIT_NATIVE)
  add_compile_options(-march=native)
endif()
if(SKINFIT_SANITIZE OR SKINFIT_FUZZ)
  # A sanitizer's report needs file and line: clang's line tables give them
  # at a fifth less compile time than full debug information.
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set(_skinfit_debug_info -gline-tables-only)
  else()
    set(_skinfit_debug_info -g)
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
                      ${_skinfit_debug_info})
  add_link_options(-fsanitize=address,undefined)
endif()
if(SKINFIT_FUZZ AND NOT SKINFIT_SANITIZE)
  # A tree of the harnesses alone, everything instrumented for libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link)
  set(SKINFIT_BUILD_TESTS OFF)
  set(SKINFIT_BUILD_BENCH OFF)
endif()

# model: plain value types and the evaluators.
add_library(skinfit_model STATIC
  model/animation.cc
  model/deformer.cc
  model/dqs.cc
  model/example_set.cc
  model/helper_bone.cc
  model/lbs.cc
  model/mesh.cc
  model/mwe.cc
  model/pose.cc
  model/rig.cc
  model/skeleton.cc
  model/skin_weights.cc
  model/transform.cc
  model/weld.cc)
target_include_directories(skinfit_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(skinfit_model PUBLIC Eigen3::Eigen)
add_library(skinfit::model ALIAS skinfit_model)

# tinygltf is compiled here, without image codecs (skinfit never decodes
# images; it carries them through unchanged), and is private to skinfit_io.
add_library(skinfit_tinygltf STATIC io/tinygltf_impl.cc)
target_link_libraries(skinfit_tinygltf PUBLIC nlohmann_json::nlohmann_json)
set_target_properties(skinfit_tinygltf PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(skinfit_tinygltf PRIVATE -w)
# Every file that includes tiny_gltf.h must see the same configuration.
target_compile_definitions(skinfit_tinygltf PUBLIC TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE
                           TINYGLTF_NO_EXTERNAL_IMAGE)

# io: file formats, converting to model types at the boundary.
add_library(skinfit_io STATIC
  io/assimp_mesh.cc
  io/atomic_file.cc
  io/batch_files.cc
  io/bvh_reader.cc
  io/bvh_writer.cc
  io/collada_scan.cc
  io/control_points.cc
  io/correspondence.cc
  io/assimp_reader.cc
  io/isolated_call.cc
  io/fbx_writer.cc
  io/file_kind.cc
  io/gltf_internal.cc
  io/gltf_primitives.cc
  io/gltf_reader.cc
  io/gltf_schema.cc
  io/gltf_repack.cc
  io/gltf_writer.cc
  io/helper_json.cc
  io/load_examples.cc
  io/manifest_json.cc
  io/npy.cc
  io/obj_io.cc
  io/gltf_target.cc
  io/target_map.cc
  io/target_pick.cc
  io/target_space.cc
  io/text_util.cc io/input_files.cc io/messages.cc
  io/uri_rule.cc
  io/reference_json.cc
  io/rig_reader.cc
  io/sequence.cc)
find_package(Threads REQUIRED)
# assimp reads FBX and Collada (io/assimp_reader.cc); private to skinfit_io.
find_package(assimp REQUIRED)
# zlib inflates FBX's compressed arrays (io/control_points.cc).
find_package(ZLIB REQUIRED)
target_link_libraries(skinfit_io PUBLIC skinfit_model nlohmann_json::nlohmann_json
                      PRIVATE skinfit_tinygltf Threads::Threads assimp::assimp ZLIB::ZLIB)
add_library(skinfit::io ALIAS skinfit_io)

if(SKINFIT_FUZZ AND SKINFIT_SANITIZE)
  # One tree for the tests under ASan and the harnesses (.ci/run): the
  # parsers the harnesses drive carry libFuzzer's coverage instrumentation,
  # the rest of the library is as in any ASan tree.
  target_compile_options(skinfit_io PRIVATE -fsanitize=fuzzer-no-link)
  target_compile_options(skinfit_tinygltf PRIVATE -fsanitize=fuzzer-no-link)
  add_subdirectory(fuzz)
elseif(SKINFIT_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

# solver: the fitting.
add_library(skinfit_solver STATIC
  solver/bind.cc
  solver/rig_embed.cc solver/rig_templates.cc
  solver/evaluation.cc
  solver/helper_fit.cc solver/helper_placement.cc solver/free_helper.cc
  solver/mwe_fit.cc
  solver/parallel.cc
  solver/procrustes.cc
  solver/product_kernel.cc
  solver/decompose.cc solver/decompose_init.cc solver/skeleton_extract.cc solver/joint_positions.cc solver/skeleton_poses.cc
  solver/range_of_motion.cc
  solver/simplex_qp.cc
  solver/option_choice.cc solver/vertex_part.cc
  solver/stage_summary.cc
  solver/synthesis.cc
  solver/turn_gram.cc
  solver/validation.cc
  solver/weight_fit.cc solver/weight_pass_a.cc solver/weight_prior_rule.cc solver/weight_vertex.cc solver/weight_welding.cc)
target_link_libraries(skinfit_solver PUBLIC skinfit_model)
find_package(Threads REQUIRED)
target_link_libraries(skinfit_solver PRIVATE Threads::Threads Ceres::ceres)
add_library(skinfit::solver ALIAS skinfit_solver)

# pipeline: the whole fit and evaluation as library calls, and their report.
add_library(skinfit_pipeline STATIC pipeline/fit_job.cc pipeline/decompose_job.cc pipeline/decompose_skeleton_job.cc pipeline/fit_options.cc pipeline/option_table.cc pipeline/decompose_options.cc pipeline/job_outputs.cc pipeline/manifest_fit.cc pipeline/batch_job.cc pipeline/html_report.cc
  pipeline/bind_job.cc pipeline/rig_job.cc pipeline/helpers_bake_job.cc pipeline/job_pages.cc pipeline/rom_job.cc pipeline/report.cc pipeline/synth_job.cc pipeline/version.cc pipeline/viewer_assets.cc)
set_source_files_properties(pipeline/version.cc PROPERTIES COMPILE_DEFINITIONS SKINFIT_VERSION="${PROJECT_VERSION}")
target_link_libraries(skinfit_pipeline PUBLIC skinfit_io skinfit_solver skinfit_model)
# The HTML report inlines three.js: the npm package `three` (its build/
# three.core.js and three.module.js are compiled into the library). Found in
# SKINFIT_THREE_DIR, else in the node_modules the tests' glTF-Validator uses,
# else in build/npm (scripts/setup.sh installs it there). Without it, `--html`
# says so.
set(SKINFIT_THREE_DIR "" CACHE PATH "the npm package three (a folder with build/three.module.js)")
set(_skinfit_three "${SKINFIT_THREE_DIR}")
foreach(candidate "${SKINFIT_GLTF_VALIDATOR_MODULES}/three" "${CMAKE_BINARY_DIR}/npm/node_modules/three"
                  "${PROJECT_SOURCE_DIR}/build/npm/node_modules/three")
  if(NOT _skinfit_three AND EXISTS "${candidate}/build/three.module.js")
    set(_skinfit_three "${candidate}")
  endif()
endforeach()
set(_skinfit_viewer_files "${PROJECT_SOURCE_DIR}/pipeline/viewer/viewer.js"
                          "${PROJECT_SOURCE_DIR}/pipeline/viewer/viewer.css"
                          "${PROJECT_SOURCE_DIR}/pipeline/viewer/helpers.js"
                          "${PROJECT_SOURCE_DIR}/pipeline/viewer/motion.js")
target_compile_definitions(skinfit_pipeline PRIVATE SKINFIT_VIEWER_DIR="${PROJECT_SOURCE_DIR}/pipeline/viewer")
if(_skinfit_three AND EXISTS "${_skinfit_three}/build/three.core.js")
  file(READ "${_skinfit_three}/package.json" _skinfit_three_package)
  string(JSON _skinfit_three_version GET "${_skinfit_three_package}" version)
  message(STATUS "three.js ${_skinfit_three_version} for the HTML report: ${_skinfit_three}")
  target_compile_definitions(skinfit_pipeline PRIVATE SKINFIT_THREE_DIR="${_skinfit_three}"
                             SKINFIT_THREE_VERSION="${_skinfit_three_version}")
  list(APPEND _skinfit_viewer_files "${_skinfit_three}/build/three.core.js" "${_skinfit_three}/build/three.module.js")
  set(SKINFIT_HAVE_THREE ON)
else()
  message(STATUS "three.js not found (SKINFIT_THREE_DIR): skinfit is built without the HTML report")
  set(SKINFIT_HAVE_THREE OFF)
endif()
set_source_files_properties(pipeline/viewer_assets.cc PROPERTIES OBJECT_DEPENDS "${_skinfit_viewer_files}")
add_library(skinfit::pipeline ALIAS skinfit_pipeline)

# cli: flags -> options -> library call -> exit code.
add_library(skinfit_cli STATIC cli/batch_command.cc cli/bind_command.cc cli/rig_command.cc cli/commands.cc cli/decompose_command.cc cli/eval_command.cc cli/fit_command.cc cli/synth_command.cc
  cli/helpers_bake_command.cc cli/rom_command.cc
  cli/progress.cc)
target_link_libraries(skinfit_cli PUBLIC skinfit_pipeline skinfit_io skinfit_solver skinfit_model CLI11::CLI11)
add_executable(skinfit cli/main.cc)
target_link_libraries(skinfit PRIVATE skinfit_cli)

if(SKINFIT_WITH_PYTHON)
  add_subdirectory(python)
endif()
if(SKINFIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SKINFIT_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: the bench target is not built")
  endif()
endif()
