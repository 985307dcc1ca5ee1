# The Python package's tests (pytest, Debian's python3-pytest), run by ctest with the package
# from the build tree on PYTHONPATH and the interpreter CMake found (Python3_EXECUTABLE). One
# ctest per file, so `ctest -j` runs them side by side. No .pytest_cache or __pycache__ is
# written into the source tree.
set(_chimera_py_env
  "PYTHONPATH=${PROJECT_BINARY_DIR}/hybrid/python"
  "PYTHONDONTWRITEBYTECODE=1"
  "CHIMERA_DEMO_EXE=$<TARGET_FILE:chimera-demo>")
foreach(name drop errors views compare report game snapshot)
  add_test(NAME chimera_python_${name}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py)
  set_tests_properties(chimera_python_${name} PROPERTIES
                       ENVIRONMENT "${_chimera_py_env}" TIMEOUT 300 LABELS python)
endforeach()

# The stubs committed in hybrid/python/chimera/__init__.pyi are what make_stubs.py makes from
# the built module (a new binding without its stub fails here).
add_test(NAME chimera_python_stubs
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/hybrid/python/make_stubs.py
                 --check ${PROJECT_SOURCE_DIR}/hybrid/python/chimera/__init__.pyi)
set_tests_properties(chimera_python_stubs PROPERTIES
                     ENVIRONMENT "${_chimera_py_env}" TIMEOUT 60 LABELS python)

# `cmake --install --component python` into a prefix inside the build tree, then import the
# installed package from there (not from the build tree) and load a scene it carries.
if(IS_ABSOLUTE "${CHIMERA_PYTHON_INSTALL_DIR}")
  message(STATUS "chimera_python_install: not registered (CHIMERA_PYTHON_INSTALL_DIR is absolute)")
else()
  add_test(NAME chimera_python_install
           COMMAND ${CMAKE_COMMAND}
                   -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/install-test
                   -DSITE=${CHIMERA_PYTHON_INSTALL_DIR}
                   -DPYTHON=${Python3_EXECUTABLE}
                   -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/installed_check.py
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install_check.cmake)
  set_tests_properties(chimera_python_install PROPERTIES TIMEOUT 120 LABELS "python;install")
endif()
