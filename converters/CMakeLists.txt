# Each reader and each algorithm is its own file in src/.
file(GLOB CONVERTER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(metacell_converters ${CONVERTER_SOURCES})
target_include_directories(metacell_converters PUBLIC include PRIVATE src)
target_link_libraries(metacell_converters
  PRIVATE pugixml::pugixml ZLIB::ZLIB PkgConfig::NETCDF PkgConfig::MUPARSER metacell_tetgen CGAL::CGAL nlohmann_json::nlohmann_json)
