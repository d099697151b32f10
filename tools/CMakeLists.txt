find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# The command-line options the tools and samples share, on CLI11 (common/options.h).
add_library(vkadf_tool_options STATIC common/options.cpp)
target_link_libraries(vkadf_tool_options PUBLIC vkadf CLI11::CLI11)
target_include_directories(vkadf_tool_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(vkadf_tool_options PRIVATE -Wall -Wextra)

add_executable(vkadf_cli
  vkadf/main.cpp vkadf/cli.cpp vkadf/cmd_build.cpp vkadf/cmd_render.cpp vkadf/cmd_info.cpp
  vkadf/cmd_query.cpp vkadf/cmd_compare.cpp vkadf/cmd_bench.cpp vkadf/cmd_assemble.cpp vkadf/scene.cpp
  vkadf/bench_replay.cpp vkadf/bench_host_lighting.cpp)
set_target_properties(vkadf_cli PROPERTIES OUTPUT_NAME vkadf RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(vkadf_cli PRIVATE vkadf vkadf_tool_options nlohmann_json::nlohmann_json)
target_include_directories(vkadf_cli PRIVATE ${CMAKE_SOURCE_DIR}/engine/src ${CMAKE_SOURCE_DIR})
target_compile_options(vkadf_cli PRIVATE -Wall -Wextra)

# ---- Install (owner: packaging) ----------------------------------------------------------
include(GNUInstallDirs)
install(TARGETS vkadf_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# ---- end of install block ----------------------------------------------------------------

# The reproduction runner: regenerates results/ (report, tables and figures of the chapter).
add_executable(vkadf_reproduce reproduce/main.cpp reproduce/report.cpp reproduce/cost.cpp reproduce/meshes.cpp reproduce/figures.cpp reproduce/frame_time.cpp)
set_target_properties(vkadf_reproduce PROPERTIES OUTPUT_NAME vkadf-reproduce RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(vkadf_reproduce PRIVATE vkadf vkadf_tool_options nlohmann_json::nlohmann_json)
target_include_directories(vkadf_reproduce PRIVATE ${CMAKE_SOURCE_DIR}/engine/src ${CMAKE_SOURCE_DIR})
target_compile_options(vkadf_reproduce PRIVATE -Wall -Wextra)

# The OpenVDB peer for benchmarks, built only when libopenvdb-dev is installed.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/openvdb_peer/CMakeLists.txt)
  add_subdirectory(openvdb_peer)
endif()

# The benchmark scenes and the Embree peer that ray-casts them (docs/benchmarks.md, "Scenes").
add_subdirectory(scene_gen)
add_subdirectory(embree_peer)
