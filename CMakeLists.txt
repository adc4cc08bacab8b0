# CTest for fabric_dolfinx: the pytest suite serially and on 2 MPI ranks, and each demo in
# demos/*.py on 2 ranks with --quick. Nothing is compiled.
#
#   bash scripts/setup.sh install          # Debian packages, .venv, editable install
#   cmake -S . -B build
#   ctest --test-dir build --output-on-failure
cmake_minimum_required(VERSION 3.18)
project(fabric_dolfinx LANGUAGES NONE)

set(FDX_NPROCS 2 CACHE STRING "MPI ranks for the parallel tests and the demos")

# ---- Python: the repository's venv if there is one, else Debian's interpreter --------------------
if(NOT DEFINED Python3_EXECUTABLE)
  if(EXISTS "${CMAKE_SOURCE_DIR}/.venv/bin/python")
    set(_fdx_python "${CMAKE_SOURCE_DIR}/.venv/bin/python")
  else()
    set(_fdx_python "/usr/bin/python3")
  endif()
  set(Python3_EXECUTABLE "${_fdx_python}" CACHE FILEPATH "Python interpreter that runs the tests")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
message(STATUS "fabric_dolfinx: Python ${Python3_VERSION} at ${Python3_EXECUTABLE}")

execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c "import dolfinx; print(dolfinx.__version__)"
  OUTPUT_VARIABLE FDX_DOLFINX_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _fdx_rc ERROR_QUIET)
if(_fdx_rc EQUAL 0)
  message(STATUS "fabric_dolfinx: dolfinx ${FDX_DOLFINX_VERSION}")
else()
  message(WARNING "${Python3_EXECUTABLE} cannot import dolfinx: run `bash scripts/setup.sh install` first")
endif()
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c "import importlib.util as u; assert u.find_spec('fabric_dolfinx')"
  WORKING_DIRECTORY /
  RESULT_VARIABLE _fdx_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _fdx_rc EQUAL 0)
  message(WARNING "${Python3_EXECUTABLE} does not find fabric_dolfinx: run `bash scripts/setup.sh install` first")
endif()

# ---- MPI launcher ---------------------------------------------------------------------------------
# FindMPI only needs to find mpiexec here (no language is enabled, nothing is linked).
find_package(MPI)
if(MPIEXEC_EXECUTABLE)
  message(STATUS "fabric_dolfinx: MPI launcher ${MPIEXEC_EXECUTABLE}")
else()
  message(WARNING "mpiexec not found (install openmpi-bin): the MPI tests and demos are not registered")
endif()

# Open MPI refuses to run as root without the first two; the oversubscribe settings let
# ${FDX_NPROCS} ranks run on fewer cores (Open MPI 4 reads OMPI_MCA_*, Open MPI 5 PRTE_MCA_*).
set(FDX_TEST_ENV
  "OMPI_ALLOW_RUN_AS_ROOT=1"
  "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1"
  "OMPI_MCA_rmaps_base_oversubscribe=1"
  "PRTE_MCA_rmaps_default_mapping_policy=:oversubscribe"
  "PYTHONDONTWRITEBYTECODE=1")

set(FDX_MPIRUN "${MPIEXEC_EXECUTABLE}" ${MPIEXEC_NUMPROC_FLAG} ${FDX_NPROCS} ${MPIEXEC_PREFLAGS})

enable_testing()

# ---- the pytest suite -----------------------------------------------------------------------------
# pytest's exit code 5 (no tests collected) is non-zero, so CTest counts it as a failure.
add_test(NAME pytest-serial
  COMMAND "${Python3_EXECUTABLE}" -m pytest tests -q --color=no
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}")
set_tests_properties(pytest-serial PROPERTIES
  ENVIRONMENT "${FDX_TEST_ENV}" TIMEOUT 1500 LABELS "pytest;serial")

if(MPIEXEC_EXECUTABLE)
  add_test(NAME pytest-mpi${FDX_NPROCS}
    COMMAND ${FDX_MPIRUN} "${Python3_EXECUTABLE}" -m pytest tests -q --color=no
    WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}")
  set_tests_properties(pytest-mpi${FDX_NPROCS} PROPERTIES
    ENVIRONMENT "${FDX_TEST_ENV}" TIMEOUT 1500 LABELS "pytest;mpi"
    PROCESSORS ${FDX_NPROCS})
endif()

# ---- the demos ------------------------------------------------------------------------------------
# Each demos/NAME.py runs on ${FDX_NPROCS} ranks with --quick, in its own folder
# build/demo-output/NAME/ (so the source tree gets no output). CONFIGURE_DEPENDS re-globs at
# build time; a new demo also appears after re-running cmake.
file(GLOB FDX_DEMOS CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/demos/*.py")
list(SORT FDX_DEMOS)
list(LENGTH FDX_DEMOS _fdx_ndemos)
message(STATUS "fabric_dolfinx: ${_fdx_ndemos} demo(s) in demos/")
if(MPIEXEC_EXECUTABLE)
  foreach(_demo IN LISTS FDX_DEMOS)
    get_filename_component(_name "${_demo}" NAME_WE)
    set(_dir "${CMAKE_BINARY_DIR}/demo-output/${_name}")
    file(MAKE_DIRECTORY "${_dir}")
    add_test(NAME demo-${_name}
      COMMAND ${FDX_MPIRUN} "${Python3_EXECUTABLE}" "${_demo}" --quick
      WORKING_DIRECTORY "${_dir}")
    set_tests_properties(demo-${_name} PROPERTIES
      ENVIRONMENT "${FDX_TEST_ENV}" TIMEOUT 600 LABELS "demo;mpi"
      PROCESSORS ${FDX_NPROCS})
  endforeach()
endif()
