find_package(GTest REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
include(GoogleTest)

# One executable per tests/test_*.cpp; every TEST becomes its own CTest test.
file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
get_filename_component(shared_dir "${CMAKE_SOURCE_DIR}/../shared" ABSOLUTE)
foreach(source ${test_sources})
  get_filename_component(name "${source}" NAME_WE)
  add_executable(${name} ${source} support.cpp)
  target_link_libraries(${name} PRIVATE vkadf GTest::gtest GTest::gtest_main Threads::Threads nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/engine/src ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    VKADF_SHARED_DIR="${shared_dir}"
    VKADF_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    VKADF_CLI="$<TARGET_FILE:vkadf_cli>")
  add_dependencies(${name} vkadf_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# test_viewer runs the viewer binary.
if(TARGET test_viewer AND TARGET vkadf_viewer)
  add_dependencies(test_viewer vkadf_viewer)
endif()
if(TARGET test_openvdb_peer AND TARGET vkadf_openvdb_peer)
  add_dependencies(test_openvdb_peer vkadf_openvdb_peer)
endif()
if(TARGET test_embed AND TARGET vkadf_embed)
  add_dependencies(test_embed vkadf_embed)
endif()
if(TARGET test_reproduce AND TARGET vkadf_reproduce)
  add_dependencies(test_reproduce vkadf_reproduce)
endif()
