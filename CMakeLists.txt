cmake_minimum_required(VERSION 3.25)
project(metacell VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(METACELL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(METACELL_WERROR "Treat warnings as errors" ON)

add_compile_options(-Wall -Wextra)
if(METACELL_WERROR)
  add_compile_options(-Werror)
endif()
# GCC 12's SLP vectorizer drops double->float->double round trips of array elements (seen with
# 12.2.0 at -O2: a loop `x = double(float(x))` over a std::array<double,3> becomes a no-op). The
# container's exact bounds and the weld at stored precision rely on those casts.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-fno-tree-slp-vectorize)
endif()
if(METACELL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- dependencies: every missing one names the Debian package that provides it ---
function(metacell_require found what package)
  if(NOT ${found})
    message(FATAL_ERROR "metacell: ${what} not found. Install the Debian package '${package}' "
                        "(or run: sudo bash .ci/install-deps).")
  endif()
endfunction()

find_package(MPI COMPONENTS C CXX QUIET)
metacell_require(MPI_FOUND "MPI (Open MPI)" "libopenmpi-dev")

set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 COMPONENTS C QUIET)
metacell_require(HDF5_FOUND "HDF5" "libhdf5-openmpi-dev")
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "metacell: found a serial HDF5 (${HDF5_INCLUDE_DIRS}); the parallel one is needed. "
                      "Install the Debian package 'libhdf5-openmpi-dev'.")
endif()

find_package(PkgConfig QUIET)
metacell_require(PkgConfig_FOUND "pkg-config" "pkg-config")
pkg_check_modules(ZSTD QUIET IMPORTED_TARGET libzstd)
metacell_require(ZSTD_FOUND "zstd" "libzstd-dev")
pkg_check_modules(MUPARSER QUIET IMPORTED_TARGET muparser)
metacell_require(MUPARSER_FOUND "muparser (field expressions)" "libmuparser-dev")
pkg_check_modules(NETCDF QUIET IMPORTED_TARGET netcdf)
metacell_require(NETCDF_FOUND "netCDF (for Exodus II)" "libnetcdf-dev")

find_package(ZLIB QUIET)
metacell_require(ZLIB_FOUND "zlib" "zlib1g-dev")
find_package(PNG QUIET)
metacell_require(PNG_FOUND "libpng" "libpng-dev")
find_package(CGAL QUIET)
metacell_require(CGAL_FOUND "CGAL" "libcgal-dev")
find_package(CLI11 CONFIG QUIET)
metacell_require(CLI11_FOUND "CLI11" "libcli11-dev")
find_package(nlohmann_json CONFIG QUIET)
metacell_require(nlohmann_json_FOUND "nlohmann-json" "nlohmann-json3-dev")
find_package(pugixml CONFIG QUIET)
metacell_require(pugixml_FOUND "pugixml" "libpugixml-dev")

find_path(TETGEN_INCLUDE_DIR tetgen.h)
find_library(TETGEN_LIBRARY tet)
if(TETGEN_INCLUDE_DIR AND TETGEN_LIBRARY)
  set(TETGEN_FOUND TRUE)
endif()
metacell_require(TETGEN_FOUND "TetGen (tetgen.h, libtet)" "libtet1.5-dev")
add_library(metacell_tetgen INTERFACE)
target_include_directories(metacell_tetgen SYSTEM INTERFACE ${TETGEN_INCLUDE_DIR})
target_compile_definitions(metacell_tetgen INTERFACE TETLIBRARY)
target_link_libraries(metacell_tetgen INTERFACE ${TETGEN_LIBRARY})

add_library(metacell_hdf5 INTERFACE)
target_include_directories(metacell_hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(metacell_hdf5 INTERFACE ${HDF5_DEFINITIONS})
target_link_libraries(metacell_hdf5 INTERFACE ${HDF5_C_LIBRARIES} MPI::MPI_C)

# Where the zstd HDF5 filter plugin lands: point HDF5_PLUGIN_PATH here.
set(METACELL_PLUGIN_DIR ${CMAKE_BINARY_DIR}/hdf5-plugins)

# --- libraries, in the direction data flows: converters -> preprocess -> format <- query, render ---
add_subdirectory(format)
add_subdirectory(converters)
add_subdirectory(preprocess)
add_subdirectory(query)
add_subdirectory(render)
add_subdirectory(tools)

option(METACELL_TESTS "Build the test suite" ON)
if(METACELL_TESTS)
  enable_testing()
  find_package(GTest QUIET)
  metacell_require(GTest_FOUND "GoogleTest" "libgtest-dev")
  add_subdirectory(tests)
endif()
