# `metacell`: the umbrella command (demo, ingest, fields, info, verify); thin over the libraries.
file(GLOB TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM TOOL_SOURCES "")
add_executable(metacell ${TOOL_SOURCES})
target_link_libraries(metacell PRIVATE metacell_preprocess metacell_query metacell_render metacell_format
  metacell_converters CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(metacell PRIVATE METACELL_VERSION="${PROJECT_VERSION}")
set_target_properties(metacell PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
