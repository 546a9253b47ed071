# The Python module hmtkit._hmtkit (pybind11 from Debian), built into build/python/hmtkit
# beside a copy of the package's Python files, so that PYTHONPATH=build/python imports it;
# setup.py (pip install .) builds the same target and packages it.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 REQUIRED CONFIG)   # pybind11-dev
pybind11_add_module(_hmtkit src/module.cpp)
target_link_libraries(_hmtkit PRIVATE hmt_io hmt_fitting hmt_design hmt_core $<BUILD_INTERFACE:hmt_options>)
set(HMT_PYTHON_PACKAGE_DIR "${PROJECT_BINARY_DIR}/python/hmtkit")
set_target_properties(_hmtkit PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${HMT_PYTHON_PACKAGE_DIR}")
add_custom_command(TARGET _hmtkit POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different "${CMAKE_CURRENT_SOURCE_DIR}/hmtkit/__init__.py" "${HMT_PYTHON_PACKAGE_DIR}/__init__.py")

if(HMT_BUILD_TESTS)
  add_test(NAME python_tests
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider "${CMAKE_CURRENT_SOURCE_DIR}/tests")
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;HMT_SOURCE_DIR=${PROJECT_SOURCE_DIR};HMT_SHARED_DATA_DIR=${HMT_SHARED_DATA_DIR};HMT_BINARY=$<TARGET_FILE:hmt>")
  add_test(NAME python_example
           COMMAND ${Python_EXECUTABLE} "${CMAKE_CURRENT_SOURCE_DIR}/examples/steady_table.py" --check)
  set_tests_properties(python_example PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python" WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
endif()
