find_package(GTest REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
include(GoogleTest)

# One executable per tests/test_*.cpp; every TEST becomes its own CTest test. main() is
# support.cpp's: GoogleTest's, plus the end-of-test validation check.
file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
# The shared data (meshes, reference samples) beside the checkout. Tests that need it skip
# without it, or fail under CI=true (tests/support.h); point it at an empty folder to see what a
# clone without it does. The environment variable of the same name overrides it at run time.
get_filename_component(default_shared_dir "${CMAKE_SOURCE_DIR}/../shared" ABSOLUTE)
set(VKADF_SHARED_DIR "${default_shared_dir}" CACHE PATH "Shared test data (meshes/, reference/)")
foreach(source ${test_sources})
  get_filename_component(name "${source}" NAME_WE)
  add_executable(${name} ${source} support.cpp)
  target_link_libraries(${name} PRIVATE vkadf GTest::gtest Threads::Threads nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/engine/src ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    VKADF_SHARED_DIR="${VKADF_SHARED_DIR}"
    VKADF_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    VKADF_CLI="$<TARGET_FILE:vkadf_cli>")
  # Only the tests that run the command line wait for it: the sanitizer build (scripts/sanitize.sh)
  # builds just the executables it runs, and the CLI would be half of that build's time.
  file(READ "${source}" test_text)
  string(FIND "${test_text}" "VKADF_CLI" runs_cli)
  if(NOT runs_cli EQUAL -1)
    add_dependencies(${name} vkadf_cli)
  endif()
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

# The GPU check's short form (scripts/gpu-check.sh --short: lavapipe, small sizes) on this build,
# so that CI runs it; the full form is for machines with a GPU.
add_test(NAME gpu_check_short
         COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/gpu-check.sh --short --build ${CMAKE_BINARY_DIR}
                 --out ${CMAKE_BINARY_DIR}/gpu-check-short
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(gpu_check_short PROPERTIES LABELS gpu-check TIMEOUT 600)
# test_embree_peer runs the scene generator and the Embree peer, and reads the peer's AO images
# with its own reader.
if(TARGET test_embree_peer)
  add_dependencies(test_embree_peer vkadf_scene_gen vkadf_embree_peer)
  target_link_libraries(test_embree_peer PRIVATE vkadf_embree_peer_core)
endif()
