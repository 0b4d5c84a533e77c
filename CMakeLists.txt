# qpik's compiled core: the extension module qpik._core (nanobind), linked against the libmujoco
# of the installed mujoco wheel and compiled with DAQP's C sources, taken from its sdist at
# configure time, with Eigen's headers from the cmeel-eigen wheel and numpy's C headers from the
# numpy wheel (no third-party source is kept in this repository).
cmake_minimum_required(VERSION 3.18)
project(qpik_core LANGUAGES NONE)

include(CheckLanguage)
check_language(C)
check_language(CXX)
if(NOT CMAKE_C_COMPILER OR NOT CMAKE_CXX_COMPILER)
  message(FATAL_ERROR
    "qpik needs a C and a C++17 compiler to build its core, and none was found: install one "
    "(Debian/Ubuntu: 'apt-get install build-essential'; or set CC and CXX), then reinstall qpik.")
endif()
enable_language(C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)

# --- MuJoCo: the library and headers of the mujoco wheel in the build environment -------------
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import mujoco, pathlib; print(pathlib.Path(mujoco.__file__).parent.as_posix())"
  OUTPUT_VARIABLE QPIK_MUJOCO_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE QPIK_MUJOCO_FOUND ERROR_QUIET)
if(NOT QPIK_MUJOCO_FOUND EQUAL 0)
  message(FATAL_ERROR
    "qpik's core builds against the mujoco Python package, which "
    "'${Python_EXECUTABLE}' cannot import: add mujoco to the build environment "
    "(pip does so from pyproject.toml's build-system requires).")
endif()
file(GLOB QPIK_MUJOCO_LIBRARY "${QPIK_MUJOCO_DIR}/libmujoco.so.*")
if(NOT QPIK_MUJOCO_LIBRARY OR NOT EXISTS "${QPIK_MUJOCO_DIR}/include/mujoco/mujoco.h")
  message(FATAL_ERROR
    "the mujoco package at ${QPIK_MUJOCO_DIR} ships no libmujoco.so.* or include/mujoco/: "
    "qpik's core needs a mujoco wheel for Linux that carries both.")
endif()
list(GET QPIK_MUJOCO_LIBRARY 0 QPIK_MUJOCO_LIBRARY)
add_library(mujoco_wheel SHARED IMPORTED)
set_target_properties(mujoco_wheel PROPERTIES
  IMPORTED_LOCATION "${QPIK_MUJOCO_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${QPIK_MUJOCO_DIR}/include")
message(STATUS "qpik: MuJoCo from ${QPIK_MUJOCO_LIBRARY}")

# --- DAQP: its C sources from the sdist, checked against a pinned hash ------------------------
set(QPIK_DAQP_VERSION 0.11.0)
set(QPIK_DAQP_SHA256 2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920)
set(QPIK_DAQP_SDIST "$ENV{QPIK_DAQP_SDIST}" CACHE FILEPATH
  "daqp-${QPIK_DAQP_VERSION}.tar.gz for offline builds (default: pip download)")
if(NOT QPIK_DAQP_SDIST)
  set(QPIK_DAQP_SDIST "${CMAKE_BINARY_DIR}/daqp-sdist/daqp-${QPIK_DAQP_VERSION}.tar.gz")
  if(NOT EXISTS "${QPIK_DAQP_SDIST}")
    message(STATUS "qpik: pip download daqp==${QPIK_DAQP_VERSION} (source distribution)")
    execute_process(
      COMMAND "${Python_EXECUTABLE}" -m pip download "daqp==${QPIK_DAQP_VERSION}"
        --no-binary :all: --no-deps --disable-pip-version-check
        -d "${CMAKE_BINARY_DIR}/daqp-sdist"
      RESULT_VARIABLE QPIK_DAQP_DOWNLOADED OUTPUT_QUIET ERROR_VARIABLE QPIK_DAQP_ERROR)
    if(NOT QPIK_DAQP_DOWNLOADED EQUAL 0 OR NOT EXISTS "${QPIK_DAQP_SDIST}")
      message(FATAL_ERROR
        "qpik's core compiles DAQP ${QPIK_DAQP_VERSION} from its source distribution, and "
        "'pip download daqp==${QPIK_DAQP_VERSION} --no-binary :all:' failed. Offline, download "
        "it elsewhere and set QPIK_DAQP_SDIST=/path/to/daqp-${QPIK_DAQP_VERSION}.tar.gz. "
        "pip said:\n${QPIK_DAQP_ERROR}")
    endif()
  endif()
endif()
file(SHA256 "${QPIK_DAQP_SDIST}" QPIK_DAQP_HASH)
if(NOT QPIK_DAQP_HASH STREQUAL QPIK_DAQP_SHA256)
  message(FATAL_ERROR
    "${QPIK_DAQP_SDIST} has SHA256 ${QPIK_DAQP_HASH}, not daqp ${QPIK_DAQP_VERSION}'s "
    "${QPIK_DAQP_SHA256}: remove it, or point QPIK_DAQP_SDIST at the genuine sdist.")
endif()
set(QPIK_DAQP_DIR "${CMAKE_BINARY_DIR}/daqp-${QPIK_DAQP_VERSION}")
if(NOT EXISTS "${QPIK_DAQP_DIR}/csrc/include/api.h")
  file(ARCHIVE_EXTRACT INPUT "${QPIK_DAQP_SDIST}" DESTINATION "${CMAKE_BINARY_DIR}")
endif()
file(GLOB QPIK_DAQP_SOURCES "${QPIK_DAQP_DIR}/csrc/src/*.c")
add_library(daqp_static STATIC ${QPIK_DAQP_SOURCES})
target_include_directories(daqp_static PUBLIC "${QPIK_DAQP_DIR}/csrc/include")
set_target_properties(daqp_static PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
# The flags of the daqp Python wheel, so that both give the same steps; its allocations go to
# the solving plan's arena (src/daqp_arena.h), so that a step allocates nothing on the heap.
target_compile_options(daqp_static PRIVATE -O3 -fassociative-math -fno-signed-zeros -fno-trapping-math -w
  -include "${CMAKE_CURRENT_SOURCE_DIR}/src/daqp_arena.h")

# --- Eigen: the headers of the cmeel-eigen wheel in the build environment (header-only) --------
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import pathlib, sys; print(next(p.as_posix() for p in (pathlib.Path(s, 'cmeel.prefix', 'include', 'eigen3') for s in sys.path) if (p / 'Eigen' / 'Core').is_file()))"
  OUTPUT_VARIABLE QPIK_EIGEN_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE QPIK_EIGEN_FOUND ERROR_QUIET)
if(NOT QPIK_EIGEN_FOUND EQUAL 0)
  message(FATAL_ERROR
    "qpik's core compiles against Eigen's headers from the cmeel-eigen package, which "
    "'${Python_EXECUTABLE}' does not see: add cmeel-eigen==3.4.1 to the build environment "
    "(pip does so from pyproject.toml's build-system requires).")
endif()
message(STATUS "qpik: Eigen from ${QPIK_EIGEN_DIR}")

# --- numpy: its bit generators' (numpy/random/bitgen.h) and arrays' C interface (arrayobject.h)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import numpy; print(numpy.get_include())"
  OUTPUT_VARIABLE QPIK_NUMPY_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE QPIK_NUMPY_FOUND ERROR_QUIET)
if(NOT QPIK_NUMPY_FOUND EQUAL 0 OR NOT EXISTS "${QPIK_NUMPY_DIR}/numpy/random/bitgen.h")
  message(FATAL_ERROR
    "qpik's core draws its random restarts and reads its targets through numpy's C interface "
    "(numpy/random/bitgen.h, numpy/arrayobject.h), which '${Python_EXECUTABLE}' does not "
    "provide: add numpy to the "
    "build environment (pip does so from pyproject.toml's build-system requires).")
endif()
message(STATUS "qpik: numpy's headers from ${QPIK_NUMPY_DIR}")

# --- The extension ------------------------------------------------------------------------------
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
find_package(nanobind CONFIG REQUIRED)

# Every kernel's file, found here: a new kernel registers itself (QPIK_TASK_KERNEL in its own file)
# and needs no edit of this list. The kernels are compiled into the module itself, not into a
# static library, so that their registrars are linked and run as it loads.
file(GLOB QPIK_KERNEL_SOURCES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/src/tasks/*.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/src/limits/*.cpp")
nanobind_add_module(_core NB_STATIC NOMINSIZE
  src/arena.cpp
  src/module.cpp
  src/kernels.cpp
  src/plan.cpp
  src/solve.cpp
  src/hierarchy.cpp
  src/se3.cpp
  src/track.cpp
  ${QPIK_KERNEL_SOURCES})
target_include_directories(_core PRIVATE src)
target_include_directories(_core SYSTEM PRIVATE "${QPIK_EIGEN_DIR}" "${QPIK_NUMPY_DIR}")
target_compile_options(_core PRIVATE -Wall -Wextra)
find_package(Threads REQUIRED)  # solve_many's threads
target_link_libraries(_core PRIVATE mujoco_wheel daqp_static Threads::Threads)
# The extension sits in site-packages/qpik/, beside site-packages/mujoco/.
set_target_properties(_core PROPERTIES
  BUILD_RPATH "${QPIK_MUJOCO_DIR}"
  INSTALL_RPATH "$ORIGIN/../mujoco")

install(TARGETS _core LIBRARY DESTINATION qpik)
install(FILES "${QPIK_DAQP_DIR}/LICENSE" DESTINATION qpik/_licenses RENAME DAQP-LICENSE)
install(FILES src/Eigen-NOTICE DESTINATION qpik/_licenses)
if(NOT SKBUILD_STATE STREQUAL "editable")
  install(DIRECTORY robots/ DESTINATION qpik/data/robots)
  install(DIRECTORY tasks/ DESTINATION qpik/data/tasks FILES_MATCHING PATTERN "*.toml")
endif()
