# The Python module (import paintbake): the C extension _paintbake, built on
# the public C API and linked to libpaintbake, plus the pure-Python package
# around it, assembled in ${CMAKE_CURRENT_BINARY_DIR} so that
# PYTHONPATH=<build>/python imports the build tree's module.
#
# Debian's /usr/bin/python3 is the interpreter (its numpy is Debian's): a
# different python3 earlier on PATH (pyenv, a venv) has other headers and
# usually no numpy.  PB_PYTHON defaults ON only when that interpreter's
# development files and numpy headers are found, so the library and CLI
# build without Python.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy QUIET)
set(PB_PYTHON_FOUND OFF)
if(Python3_Development.Module_FOUND AND Python3_NumPy_FOUND)
  set(PB_PYTHON_FOUND ON)
endif()
option(PB_PYTHON "Build the Python module (needs python3-dev and python3-numpy)" ${PB_PYTHON_FOUND})
if(NOT PB_PYTHON)
  if(NOT PB_PYTHON_FOUND)
    set(PB_PYTHON_REASON "Python 3 development files or numpy headers not found for ${Python3_EXECUTABLE}"
        CACHE INTERNAL "")
  else()
    set(PB_PYTHON_REASON "configured with -DPB_PYTHON=OFF" CACHE INTERNAL "")
  endif()
  message(STATUS "paintbake Python module: off (${PB_PYTHON_REASON})")
  return()
endif()
if(NOT PB_PYTHON_FOUND)
  message(FATAL_ERROR "PB_PYTHON=ON but ${Python3_EXECUTABLE} has no development files or numpy headers "
                      "(Debian: apt-get install python3-dev python3-numpy)")
endif()
set(PB_PYTHON_REASON "" CACHE INTERNAL "")
message(STATUS "paintbake Python module: ${Python3_EXECUTABLE} ${Python3_VERSION}, numpy ${Python3_NumPy_VERSION}")

file(GLOB PB_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.c)
Python3_add_library(paintbake_python MODULE WITH_SOABI ${PB_PYTHON_SOURCES})
set(PB_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/paintbake)
set_target_properties(paintbake_python PROPERTIES OUTPUT_NAME _paintbake
                      LIBRARY_OUTPUT_DIRECTORY ${PB_PYTHON_PACKAGE_DIR} C_VISIBILITY_PRESET hidden)
target_link_libraries(paintbake_python PRIVATE paintbake::paintbake Python3::NumPy m)
# CPython's own macros (PyObject_HEAD, PyVarObject_HEAD_INIT) trip
# -Wpedantic's and -Wmissing-field-initializers' rules; the rest apply.
target_compile_options(paintbake_python PRIVATE ${PB_WARNINGS} -Wno-missing-field-initializers)
# The package's Python files beside the extension, copied whenever they change.
set(PB_PYTHON_COPIES)
foreach(f __init__.py __init__.pyi py.typed)
  add_custom_command(OUTPUT ${PB_PYTHON_PACKAGE_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/paintbake/${f}
            ${PB_PYTHON_PACKAGE_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/paintbake/${f})
  list(APPEND PB_PYTHON_COPIES ${PB_PYTHON_PACKAGE_DIR}/${f})
endforeach()
add_custom_target(paintbake_python_package ALL DEPENDS ${PB_PYTHON_COPIES})
add_dependencies(paintbake_python paintbake_python_package)
set(PB_PYTHON_PATH ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL "PYTHONPATH of the built module")
