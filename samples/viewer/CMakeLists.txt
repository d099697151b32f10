# vkadf-viewer: GLFW window + swapchain around the tracer. It sits next to the `vkadf` tool in
# the build folder, where tests/test_viewer.cpp looks for it.
add_executable(vkadf_viewer main.cpp swapchain.cpp)
set_target_properties(vkadf_viewer PROPERTIES OUTPUT_NAME vkadf-viewer RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(vkadf_viewer PRIVATE vkadf vkadf_tool_options glfw)
# gpu/resources.h: the engine's image/buffer/barrier helpers; shaders/layout.h: the instance target's words.
target_include_directories(vkadf_viewer PRIVATE ${CMAKE_SOURCE_DIR}/engine/src ${CMAKE_SOURCE_DIR})
target_compile_options(vkadf_viewer PRIVATE -Wall -Wextra)
# The Dear ImGui panel (panel.cpp, overlay.cpp) when libimgui-dev is there; without it the viewer
# builds as before and runs as with --no-ui, so a machine without the package loses only the panel.
if(TARGET PkgConfig::IMGUI)
  target_sources(vkadf_viewer PRIVATE overlay.cpp panel.cpp)
  target_link_libraries(vkadf_viewer PRIVATE PkgConfig::IMGUI)
  target_compile_definitions(vkadf_viewer PRIVATE VKADF_VIEWER_UI=1)
else()
  message(STATUS "vkadf: Dear ImGui not found (pkg-config imgui: libimgui-dev): vkadf-viewer is built without its panel")
endif()
