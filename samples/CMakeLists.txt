# samples: the viewer (needs GLFW; skipped without it).
if(TARGET glfw)
  add_subdirectory(viewer)
else()
  message(STATUS "vkadf: GLFW not found (libglfw3-dev): vkadf-viewer is not built")
endif()

add_subdirectory(embed)
