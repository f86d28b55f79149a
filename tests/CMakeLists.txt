include(GoogleTest)
# Programs started by mpirun: Open MPI unloads its plugins at exit, so LeakSanitizer sees their
# one-time allocations as "<unknown module>" frames no suppression can name. Leak checks stay on for
# every other test; address and undefined-behaviour checks stay on everywhere.
set(METACELL_MPI_TEST_ENV "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
get_filename_component(METACELL_SHARED_DATA ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)

# Every tests/<name>_test.cpp is one GoogleTest program.
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE metacell_preprocess metacell_query metacell_render metacell_format
    metacell_converters metacell_hdf5 GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    METACELL_SHARED_DATA="${METACELL_SHARED_DATA}"
    METACELL_BINARY_DIR="${CMAKE_BINARY_DIR}"
    METACELL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # One entry only: gtest_discover_tests drops all but the first of a list. Our own programs register
  # the zstd filter in-process, so they need no HDF5_PLUGIN_PATH.
  set(test_env "HDF5_PLUGIN_PATH=${METACELL_PLUGIN_DIR}")
  if(name MATCHES "driver")
    set(test_env ${METACELL_MPI_TEST_ENV})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${test_env}")
endforeach()

# The preprocessing test also checks internals (the external sort).
target_include_directories(preprocess_test PRIVATE ${CMAKE_SOURCE_DIR}/preprocess/src)

# Python tests against the real clients (h5py, VTK 9.1, h5dump): each tests/<name>_test.py.
file(GLOB PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.py)
foreach(py ${PY_TESTS})
  get_filename_component(name ${py} NAME_WE)
  add_test(NAME py.${name} COMMAND /usr/bin/python3 ${py})
  set_tests_properties(py.${name} PROPERTIES ENVIRONMENT
    "HDF5_PLUGIN_PATH=${METACELL_PLUGIN_DIR};METACELL_SANITIZED=$<BOOL:${METACELL_SANITIZE}>;METACELL_BIN=${CMAKE_BINARY_DIR};METACELL_SHARED_DATA=${METACELL_SHARED_DATA};METACELL_SOURCE_DIR=${CMAKE_SOURCE_DIR};${METACELL_MPI_TEST_ENV}")
endforeach()

# MPI programs, run under mpirun with several ranks.
find_program(MPIRUN NAMES mpirun REQUIRED)
add_executable(format_mpiio_check format_mpiio_check.cpp)
target_link_libraries(format_mpiio_check PRIVATE metacell_preprocess metacell_format metacell_converters MPI::MPI_CXX)
foreach(np 1 2 3)
  add_test(NAME format.mpiio.np${np}
    COMMAND ${MPIRUN} --oversubscribe -np ${np} $<TARGET_FILE:format_mpiio_check> ${CMAKE_CURRENT_BINARY_DIR}/mpiio_np${np}.hdf)
  set_tests_properties(format.mpiio.np${np} PROPERTIES ENVIRONMENT
    "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;${METACELL_MPI_TEST_ENV}")
endforeach()
