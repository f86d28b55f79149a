file(GLOB PREPROCESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(metacell_preprocess ${PREPROCESS_SOURCES})
target_include_directories(metacell_preprocess PUBLIC include PRIVATE src)
target_link_libraries(metacell_preprocess PUBLIC metacell_converters metacell_format)
