find_package(GTest REQUIRED)
include(GoogleTest)

# The Khronos glTF-Validator (npm package gltf-validator) checks every glTF the
# writer tests produce. .ci/run installs it; point SKINFIT_GLTF_VALIDATOR_MODULES
# at the node_modules folder that holds it. Without it those checks are
# skipped (and say so).
find_program(SKINFIT_NODE node)
set(SKINFIT_GLTF_VALIDATOR_MODULES "" CACHE PATH "node_modules folder containing gltf-validator")

# Where every optional tool must be there (CI: .ci/run exports
# SKINFIT_REQUIRE_TOOLS=1), a test that needs a missing one (the glTF-Validator,
# three.js, node, Blender, a browser, Python with pybind11, Slurm) fails;
# elsewhere it is a visible skip (gtest / ctest "Skipped"), never a pass.
if("$ENV{SKINFIT_REQUIRE_TOOLS}" STREQUAL "1")
  set(SKINFIT_REQUIRE_TOOLS ON)
else()
  set(SKINFIT_REQUIRE_TOOLS OFF)
endif()
message(STATUS "skinfit tests: every optional tool required: ${SKINFIT_REQUIRE_TOOLS}")

# A stand-in for a suite whose tool is missing: skipped, or failed where
# every tool is required.
function(skinfit_missing_tool_test name label why)
  if(SKINFIT_REQUIRE_TOOLS)
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E false)
    set_tests_properties(${name} PROPERTIES LABELS ${label})
    message(WARNING "${name}: ${why}; SKINFIT_REQUIRE_TOOLS=1 makes it fail")
  else()
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E echo "${why}: skipped")
    set_tests_properties(${name} PROPERTIES LABELS ${label} SKIP_REGULAR_EXPRESSION "skipped")
  endif()
endfunction()

# One test executable per module; each test is registered with CTest.
function(skinfit_test name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE GTest::gtest_main skinfit_pipeline skinfit_io skinfit_solver skinfit_model)
  target_compile_definitions(${name} PRIVATE
    SKINFIT_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/fixtures"
    SKINFIT_BINARY="$<TARGET_FILE:skinfit>"
    SKINFIT_NODE="${SKINFIT_NODE}"
    SKINFIT_VALIDATOR_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/tools/validate_gltf.mjs"
    SKINFIT_THREE_SKIN_SCRIPT="${PROJECT_SOURCE_DIR}/tools/reference/three_skin.mjs"
    SKINFIT_HELPERS_CHECK_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/tools/helpers_check.mjs"
    SKINFIT_VALIDATOR_MODULES="${SKINFIT_GLTF_VALIDATOR_MODULES}"
    SKINFIT_REQUIRE_TOOLS=$<BOOL:${SKINFIT_REQUIRE_TOOLS}>)
  # The headers every test file parses (GoogleTest, Eigen, nlohmann/json, the
  # standard library's), compiled once per test executable.
  target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry> <nlohmann/json.hpp>
    <filesystem> <string> <vector> <functional> <sstream>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120)
endfunction()

skinfit_test(model_test
  model/animation_test.cc
  model/dqs_test.cc
  model/helper_bone_test.cc
  model/lbs_test.cc
  model/pose_test.cc
  model/skin_weights_test.cc
  model/transform_test.cc
  model/weld_test.cc)

skinfit_test(io_test
  io/atomic_file_test.cc
  io/bvh_reader_test.cc
  io/bvh_writer_test.cc
  io/assimp_reader_test.cc
  io/fbx_writer_test.cc
  io/gltf_reader_test.cc
  io/gltf_writer_test.cc
  io/helper_json_test.cc
  io/isolated_call_test.cc
  io/manifest_test.cc
  io/npy_test.cc
  io/obj_io_test.cc
  io/control_points_test.cc
  io/target_map_test.cc
  io/uri_rule_test.cc
  io/reference_test.cc)

skinfit_test(solver_test
  solver/bind_test.cc
  solver/rig_embed_test.cc
  solver/decompose_test.cc
  solver/helper_fit_test.cc
  solver/helper_truth_test.cc
  solver/helper_trial_test.cc
  solver/mwe_fit_test.cc
  solver/parallel_test.cc
  solver/range_of_motion_test.cc
  solver/simplex_qp_test.cc
  solver/skeleton_extract_test.cc
  solver/turn_gram_test.cc
  solver/validation_test.cc
  solver/weight_fit_test.cc)

skinfit_test(pipeline_test pipeline/decompose_options_test.cc pipeline/jobs_test.cc pipeline/fit_job_test.cc pipeline/fit_options_test.cc pipeline/html_report_test.cc
  pipeline/rom_job_test.cc)
target_compile_definitions(pipeline_test PRIVATE SKINFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(pipeline_test skinfit)

skinfit_test(cli_test cli/atomic_write_test.cc cli/bad_input_test.cc cli/batch_test.cc cli/bind_test.cc cli/rig_test.cc cli/cli_test.cc
  cli/dcc_order_test.cc cli/decompose_test.cc cli/eval_test.cc cli/fit_inputs_test.cc cli/fit_test.cc
  cli/helpers_bake_test.cc cli/rom_test.cc cli/synth_test.cc cli/three_playback_test.cc)
add_dependencies(cli_test skinfit)

# Blender-made examples end to end (tests/blender/blender_test.py in Debian's
# Blender 3.4: its Armature and Corrective Smooth modifiers, OBJ and glTF
# exporters, tools/blender/skinfit_blender.py both ways). Label "blender":
# `ctest -LE blender` runs everything else. scripts/test.sh installs Blender.
find_program(SKINFIT_BLENDER blender)
if(SKINFIT_BLENDER)
  # blender_dcc_order: Blender's FBX rig and OBJ targets of the same mesh,
  # vertex for vertex (tests/blender/dcc_order_test.py: CesiumMan and Fox,
  # no target_rest). blender_bake: the tool's one-command bake of Fox with
  # Preserve Volume and Corrective Smooth, scored on its three actions
  # (tests/blender/bake_test.py). blender_helpers: `import` of a rig fitted
  # with helpers, every type driven in Blender, played on a motion the fit
  # never saw against skinfit's evaluation (tests/blender/helpers_test.py).
  foreach(_suite blender_examples:blender_test:900 blender_dcc_order:dcc_order_test:300 blender_bake:bake_test:600
                  blender_helpers:helpers_test:600)
    string(REPLACE ":" ";" _parts ${_suite})
    list(GET _parts 0 _name)
    list(GET _parts 1 _script)
    list(GET _parts 2 _timeout)
    add_test(NAME ${_name}
      COMMAND ${SKINFIT_BLENDER} -b --factory-startup --python-exit-code 1
              --python ${CMAKE_CURRENT_SOURCE_DIR}/blender/${_script}.py --
              --skinfit $<TARGET_FILE:skinfit> --fixtures ${PROJECT_SOURCE_DIR}/fixtures
              --work ${CMAKE_CURRENT_BINARY_DIR}/${_name}_work)
    set_tests_properties(${_name} PROPERTIES LABELS blender TIMEOUT ${_timeout})
    if(SKINFIT_REQUIRE_TOOLS)
      set_tests_properties(${_name} PROPERTIES ENVIRONMENT "SKINFIT_REQUIRE_TOOLS=1")
    else()
      # A test of the suite that skipped (the Python module not built) shows.
      set_tests_properties(${_name} PROPERTIES SKIP_REGULAR_EXPRESSION "skipped=")
    endif()
  endforeach()
else()
  skinfit_missing_tool_test(blender_examples blender "blender not installed")
  skinfit_missing_tool_test(blender_dcc_order blender "blender not installed")
  skinfit_missing_tool_test(blender_bake blender "blender not installed")
  skinfit_missing_tool_test(blender_helpers blender "blender not installed")
endif()

# The HTML report in real browsers (tests/browser/browser_test.py: Debian's
# chromium, headless, WebGL on SwiftShader). Label "browser"; scripts/test.sh
# installs chromium, firefox-esr and xvfb. The screenshot is kept in browser_artifacts/.
# Firefox ESR too where it and xvfb-run are installed (its headless mode has
# no WebGL here: it runs on a virtual X display).
find_program(SKINFIT_CHROMIUM NAMES chromium chromium-browser)
find_program(SKINFIT_FIREFOX NAMES firefox-esr firefox)
find_program(SKINFIT_XVFB_RUN xvfb-run)
set(_skinfit_firefox_args "")
if(SKINFIT_FIREFOX AND SKINFIT_XVFB_RUN)
  set(_skinfit_firefox_args --firefox ${SKINFIT_FIREFOX})
endif()
if(SKINFIT_CHROMIUM AND SKINFIT_HAVE_THREE AND EXISTS /usr/bin/python3)
  add_test(NAME browser_report
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/browser/browser_test.py
            --skinfit $<TARGET_FILE:skinfit> --chromium ${SKINFIT_CHROMIUM} ${_skinfit_firefox_args}
            --fixtures ${PROJECT_SOURCE_DIR}/fixtures --work ${CMAKE_CURRENT_BINARY_DIR}/browser_work
            --reference ${CMAKE_CURRENT_SOURCE_DIR}/browser/reference/cesium_report.png
            --artifacts ${CMAKE_CURRENT_BINARY_DIR}/browser_artifacts)
  set_tests_properties(browser_report PROPERTIES LABELS browser TIMEOUT 600)
  if(SKINFIT_REQUIRE_TOOLS AND NOT _skinfit_firefox_args)
    message(WARNING "browser_report: firefox-esr or xvfb-run not found; SKINFIT_REQUIRE_TOOLS=1 wants both browsers")
    set_property(TEST browser_report PROPERTY ENVIRONMENT "SKINFIT_MISSING_FIREFOX=1")
  endif()
else()
  skinfit_missing_tool_test(browser_report browser "chromium or three.js not found")
endif()

# The Python module (python/), with pytest (Debian: python3-pytest,
# python3-numpy). Label "python".
if(SKINFIT_WITH_PYTHON)
  add_test(NAME python_module
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_module PROPERTIES LABELS python TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SKINFIT_BINARY=$<TARGET_FILE:skinfit>;SKINFIT_FIXTURES=${PROJECT_SOURCE_DIR}/fixtures")
  add_dependencies(skinfit_python skinfit)
  set_property(TEST blender_examples APPEND PROPERTY ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SKINFIT_EXPECT_MODULE=1")
  if(SKINFIT_REQUIRE_TOOLS)
    set_property(TEST python_module APPEND PROPERTY ENVIRONMENT "SKINFIT_REQUIRE_TOOLS=1")
  else()
    # pytest's summary counts skips ("1 passed, 1 skipped"): the suite shows as skipped.
    set_tests_properties(python_module PROPERTIES SKIP_REGULAR_EXPRESSION "[0-9]+ skipped")
  endif()
elseif(SKINFIT_PYTHON AND NOT SKINFIT_SANITIZE)
  skinfit_missing_tool_test(python_module python "Python 3 headers or pybind11 not found: the Python module is not built")
endif()

# skinfit batch on a real scheduler: a local Slurm (scripts/slurm/), started
# and stopped by the test; skipped when Slurm is not installed. Label "slurm".
add_test(NAME slurm_batch
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh $<TARGET_FILE:skinfit> ${PROJECT_SOURCE_DIR}/fixtures
          ${CMAKE_CURRENT_BINARY_DIR}/slurm_work)
set_tests_properties(slurm_batch PROPERTIES LABELS slurm TIMEOUT 600 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
if(SKINFIT_REQUIRE_TOOLS)
  set_property(TEST slurm_batch PROPERTY ENVIRONMENT "SKINFIT_REQUIRE_TOOLS=1")
endif()

# The code's own rules (tools/): no function over 120 lines in the library
# folders and cli/ (tables of bindings live in python/), and every repository
# path the README and docs/ name exists.
find_program(SKINFIT_PYTHON3 python3)
if(SKINFIT_PYTHON3)
  file(GLOB _skinfit_library_sources ${PROJECT_SOURCE_DIR}/model/*.cc ${PROJECT_SOURCE_DIR}/io/*.cc
       ${PROJECT_SOURCE_DIR}/solver/*.cc ${PROJECT_SOURCE_DIR}/pipeline/*.cc ${PROJECT_SOURCE_DIR}/cli/*.cc)
  add_test(NAME function_lengths
    COMMAND ${SKINFIT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/function_lengths.py --over 120 ${_skinfit_library_sources})
  file(GLOB _skinfit_docs ${PROJECT_SOURCE_DIR}/docs/*.md)
  add_test(NAME docs_paths
    COMMAND ${SKINFIT_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_doc_paths.py ${PROJECT_SOURCE_DIR}
            ${PROJECT_SOURCE_DIR}/README.md ${_skinfit_docs})
else()
  skinfit_missing_tool_test(function_lengths tools "python3 not found")
  skinfit_missing_tool_test(docs_paths tools "python3 not found")
endif()
