# The `skinfit` Python module (pybind11). Built into build/python/: use it
# with PYTHONPATH=build/python, or install it with pip (python/setup.py; see
# docs/python.md).
pybind11_add_module(skinfit_python MODULE skinfit_python.cc py_common.cc py_jobs.cc)
set_target_properties(skinfit_python PROPERTIES OUTPUT_NAME skinfit LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(skinfit_python PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(skinfit_python PRIVATE skinfit_pipeline skinfit_io skinfit_solver skinfit_model)
