add_library(metacell_format
  src/zstd_filter.c
  src/register_filter.cpp
  src/hdf5_util.cpp
  src/layout.cpp
  src/writer.cpp
  src/reader.cpp
  src/bbio_stab.cpp
  src/verify.cpp
  src/storage.cpp
  src/allocator.cpp
  src/mpi_startup.cpp
  src/chunk_read.cpp
  src/mpi_waits.cpp)
# The unshuffle loops vectorise only at -O3 (2.6 -> 18 GB/s).
set_source_files_properties(src/chunk_read.cpp PROPERTIES COMPILE_OPTIONS -O3)
target_include_directories(metacell_format PUBLIC include PRIVATE src)
target_link_libraries(metacell_format PUBLIC MPI::MPI_CXX PRIVATE metacell_hdf5 PkgConfig::ZSTD)

# The same filter as a plugin for h5dump, h5py and ParaView (HDF5_PLUGIN_PATH). It links no
# libhdf5 at all: the host process's HDF5 (serial or parallel) supplies everything.
add_library(h5zstd MODULE src/zstd_filter.c src/zstd_plugin.c)
target_include_directories(h5zstd PRIVATE src)
target_include_directories(h5zstd SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS} ${MPI_C_INCLUDE_DIRS})
target_link_libraries(h5zstd PRIVATE PkgConfig::ZSTD)
set_target_properties(h5zstd PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${METACELL_PLUGIN_DIR}
                                        C_VISIBILITY_PRESET hidden)
if(METACELL_SANITIZE)
  # Loaded into uninstrumented h5dump/python: keep the sanitizer runtime out of it.
  target_compile_options(h5zstd PRIVATE -fno-sanitize=all)
  target_link_options(h5zstd PRIVATE -fno-sanitize=all)
endif()
