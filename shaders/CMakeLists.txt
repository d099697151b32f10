# GLSL -> SPIR-V at build time, embedded as C arrays (one header per shader).
set(VKADF_SHADERS trace.comp probe.comp)
set(VKADF_SHADER_HEADERS "")
set(shader_out "${CMAKE_CURRENT_BINARY_DIR}/spirv")
file(GLOB VKADF_SHADER_INCLUDES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.glsl"
     "${CMAKE_CURRENT_SOURCE_DIR}/*.h")
foreach(shader ${VKADF_SHADERS})
  string(REPLACE "." "_" var "${shader}")
  set(out "${shader_out}/${var}.h")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${shader_out}"
    COMMAND Vulkan::glslangValidator --quiet -V --target-env vulkan1.2
            -I${CMAKE_CURRENT_SOURCE_DIR} --vn ${var}_spirv -o "${out}"
            "${CMAKE_CURRENT_SOURCE_DIR}/${shader}"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${shader}" ${VKADF_SHADER_INCLUDES}
    COMMENT "glslang ${shader}"
    VERBATIM)
  list(APPEND VKADF_SHADER_HEADERS "${out}")
endforeach()
add_custom_target(vkadf_shaders DEPENDS ${VKADF_SHADER_HEADERS})
add_library(vkadf_shader_headers INTERFACE)
add_dependencies(vkadf_shader_headers vkadf_shaders)
target_include_directories(vkadf_shader_headers INTERFACE
  $<BUILD_INTERFACE:${shader_out}> $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>)
