# The library, laid out as the pipeline: mesh -> distance -> build -> format -> gpu -> present.
add_library(vkadf STATIC
  src/mesh/gltf_loader.cpp
  src/mesh/topology.cpp
  src/distance/closest_point.cpp
  src/distance/winding_number.cpp
  src/distance/oracle.cpp
  src/distance/exact_ray_caster.cpp
  src/build/builder.cpp
  src/format/modes.cpp
  src/format/reconstruct.cpp
  src/format/octree.cpp
  src/format/adf_file.cpp
  src/gpu/context.cpp
  src/gpu/resources.cpp
  src/gpu/upload.cpp
  src/gpu/pipeline.cpp
  src/gpu/tracer.cpp
  src/gpu/probe.cpp
  src/present/camera.cpp
  src/present/image_io.cpp
  src/present/compare.cpp
  src/present/shading.cpp
  src/present/offscreen.cpp
  src/present/exact_render.cpp
  src/util/parallel.cpp
  src/util/atomic_file.cpp
)
add_library(vkadf::vkadf ALIAS vkadf)
target_include_directories(vkadf
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vkadf
  PUBLIC Vulkan::Vulkan glm::glm
  PRIVATE vkadf_shader_headers TinyGLTF::TinyGLTF embree PkgConfig::OIIO ZLIB::ZLIB Threads::Threads)
target_compile_options(vkadf PRIVATE -Wall -Wextra)
target_compile_definitions(vkadf PUBLIC VKADF_VERSION="${PROJECT_VERSION}")
