cmake_minimum_required(VERSION 3.22)
project(vkadf VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VKADF_BUILD_TESTS "Build the test suite" ON)
option(VKADF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(VKADF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

# Dependencies: all Debian packages (scripts/install-deps.sh). See third_party_notes.md.
find_package(Threads REQUIRED)  # before glslang (TOOLCHAIN.md)
find_package(Vulkan REQUIRED COMPONENTS glslangValidator)
find_package(glm CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
# Compressed glTF: EXT_meshopt_compression (meshoptimizer's decoders), KHR_draco_mesh_compression.
find_package(meshoptimizer CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
# OpenImageIO's CMake config is broken on Debian 12; pkg-config works.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(glfw3 CONFIG QUIET)
# The viewer's Dear ImGui panel (libimgui-dev, which brings libstb-dev): optional, since the
# viewer works without it (--no-ui behaviour) and nothing else needs it.
pkg_check_modules(IMGUI QUIET IMPORTED_TARGET imgui)

add_subdirectory(shaders)
add_subdirectory(engine)
add_subdirectory(tools)
add_subdirectory(samples)

if(VKADF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

option(VKADF_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see scripts/fuzz.sh)" OFF)
if(VKADF_FUZZ)
  add_subdirectory(fuzz)
endif()
