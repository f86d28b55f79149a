# metacell_render: transfer functions, the exact segment kernel, cameras, the tile renderer, images.
file(GLOB RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER RENDER_SOURCES EXCLUDE REGEX ".*/(main|driver)\\.cpp$")
add_library(metacell_render ${RENDER_SOURCES})
target_include_directories(metacell_render PUBLIC include)
target_link_libraries(metacell_render PUBLIC metacell_format MPI::MPI_CXX
  PRIVATE PNG::PNG nlohmann_json::nlohmann_json)

# metacell-render: the MPI driver (rank 0 hosts tiles, workers render them).
add_executable(metacell-render src/main.cpp src/driver.cpp)
target_link_libraries(metacell-render PRIVATE metacell_render metacell_format CLI11::CLI11
  nlohmann_json::nlohmann_json MPI::MPI_CXX)
set_target_properties(metacell-render PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

