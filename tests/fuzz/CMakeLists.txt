# libFuzzer targets, one per reader (fuzz_<name>.cpp), built only with METACELL_FUZZ=ON and clang
# (the top CMakeLists.txt instruments every library). Seeds are generated into the build folder by
# make_seeds.py and make_container_seeds; tests/fuzz/README.md says how to run the long campaigns.
get_filename_component(METACELL_SHARED_DATA ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)
set(FUZZ_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/seeds)
set(FUZZ_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/corpus)
set(FUZZ_ARTIFACTS ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
# Seconds per target in the test suite (the long runs are by hand, see README.md).
set(METACELL_FUZZ_SECONDS 25 CACHE STRING "libFuzzer run time per target in ctest")

add_executable(make_container_seeds make_container_seeds.cpp)
target_link_libraries(make_container_seeds PRIVATE metacell_preprocess metacell_format metacell_converters)

file(GLOB FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(FUZZ_TARGETS)
foreach(src ${FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE metacell_render metacell_format metacell_converters metacell_hdf5)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  list(APPEND FUZZ_TARGETS ${name})
endforeach()
add_custom_target(metacell_fuzz DEPENDS ${FUZZ_TARGETS} make_container_seeds)

# The seeds are a test fixture, so `ctest -L fuzz` works on a fresh build folder.
add_test(NAME fuzz.seeds COMMAND ${CMAKE_COMMAND} -E env
  sh -c "rm -rf '${FUZZ_SEEDS}' && /usr/bin/python3 '${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.py' '${FUZZ_SEEDS}' '${METACELL_SHARED_DATA}' && '$<TARGET_FILE:make_container_seeds>' '${FUZZ_SEEDS}/container'")
set_tests_properties(fuzz.seeds PROPERTIES FIXTURES_SETUP fuzz_seeds LABELS fuzz)

foreach(name ${FUZZ_TARGETS})
  string(REGEX REPLACE "^fuzz_" "" short ${name})
  # The corpus folder starts from the seeds each run (no state carried between test runs); a finding
  # is written to artifacts/ and fails the test. Leaks inside HDF5 itself on damaged files (its object
  # header decoder, 1.10.8) are suppressed as in the sanitizer suite (tests/lsan.supp).
  add_test(NAME fuzz.${short} COMMAND sh -c
    "rm -rf '${FUZZ_CORPUS}/${short}' && mkdir -p '${FUZZ_CORPUS}/${short}' '${FUZZ_ARTIFACTS}' && \
     '$<TARGET_FILE:${name}>' -max_total_time=${METACELL_FUZZ_SECONDS} -rss_limit_mb=2048 -timeout=10 \
     -print_final_stats=1 -artifact_prefix='${FUZZ_ARTIFACTS}/${short}-' '${FUZZ_CORPUS}/${short}' '${FUZZ_SEEDS}/${short}'")
  set_tests_properties(fuzz.${short} PROPERTIES FIXTURES_REQUIRED fuzz_seeds LABELS fuzz
    TIMEOUT 300 ENVIRONMENT
    "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/tests/lsan.supp:print_suppressions=0;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endforeach()
