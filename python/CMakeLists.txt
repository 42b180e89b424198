# The Python module `pnpbench` (pybind11), built into build/python/ for the interpreter PNPBENCH_PYTHON
# (Debian's /usr/bin/python3 by default: the `python3` first on PATH may be another one, without numpy).
# FindPython is pointed at it explicitly so that the module's ABI is that interpreter's.
set(Python_EXECUTABLE ${PNPBENCH_PYTHON})
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

# NO_EXTRAS: no link-time optimisation of the module against the static libraries (a slow link, and the
# solvers' time is spent inside those libraries anyway).
pybind11_add_module(pnpbench_python MODULE NO_EXTRAS pnpbench_module.cc args.cc problems.cc solvers.cc sweeps.cc
                    scoring.cc files.cc)
set_target_properties(pnpbench_python PROPERTIES OUTPUT_NAME pnpbench
                                                 LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(pnpbench_python PRIVATE pnpbench::pnpbench ${OpenCV_LIBS})
# The source tree: where the module finds the shipped sweep configs by name when it is not installed.
target_compile_definitions(pnpbench_python PRIVATE PNPBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pnpbench_target_defaults(pnpbench_python)

# Installed beside the library, in the prefix's site directory of that interpreter
# (PYTHONPATH=PREFIX/lib/python3.11/site-packages).
set(PNPBENCH_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install` puts the Python module, relative to the prefix")
install(TARGETS pnpbench_python LIBRARY DESTINATION ${PNPBENCH_PYTHON_INSTALL_DIR})
