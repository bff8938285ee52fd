cmake_minimum_required(VERSION 3.25)
project(tumble VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

option(TUMBLE_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(TUMBLE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TUMBLE_BUILD_BENCHMARKS "Build the Google Benchmark tools" ON)

# Dependencies: all from Debian packages (tools/setup installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CHOLMOD REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(PkgConfig REQUIRED)
# Bullet in double precision, collision detection only: BulletCollision + LinearMath. The
# BT_USE_DOUBLE_PRECISION define must match the library (a mismatch is a silent ABI break), so
# take it from pkg-config together with the include path.
pkg_check_modules(BULLET REQUIRED bullet-float64)
find_library(BULLET_COLLISION_LIBRARY BulletCollision-float64 REQUIRED)
find_library(BULLET_LINEARMATH_LIBRARY LinearMath-float64 REQUIRED)
add_library(tumble_bullet INTERFACE)
target_include_directories(tumble_bullet SYSTEM INTERFACE ${BULLET_INCLUDE_DIRS})
target_compile_definitions(tumble_bullet INTERFACE BT_USE_DOUBLE_PRECISION)
target_link_libraries(tumble_bullet INTERFACE ${BULLET_COLLISION_LIBRARY} ${BULLET_LINEARMATH_LIBRARY})

add_library(tumble_warnings INTERFACE)
target_compile_options(tumble_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                 -Wno-sign-conversion)
if(TUMBLE_WERROR)
  target_compile_options(tumble_warnings INTERFACE -Werror)
endif()

# The library: one folder per room of the architecture (see docs/architecture.md).
file(GLOB_RECURSE TUMBLE_SOURCES CONFIGURE_DEPENDS src/*.cpp)
list(FILTER TUMBLE_SOURCES EXCLUDE REGEX "/src/cli/")
add_library(tumble STATIC ${TUMBLE_SOURCES})
target_include_directories(tumble PUBLIC include)
target_link_libraries(tumble
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE tumble_warnings CHOLMOD::CHOLMOD tinyobjloader::tinyobjloader
          tumble_bullet)
target_compile_definitions(tumble PUBLIC TUMBLE_VERSION="${PROJECT_VERSION}")

file(GLOB TUMBLE_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(tumble_cli ${TUMBLE_CLI_SOURCES})
set_target_properties(tumble_cli PROPERTIES OUTPUT_NAME tumble)
target_link_libraries(tumble_cli PRIVATE tumble tumble_warnings CLI11::CLI11)

# Random scenes with fixed seeds for the tests and benchmarks, and the gen_scene tool.
add_library(tumble_scenegen STATIC tools/scenegen/random_scenes.cpp)
target_include_directories(tumble_scenegen PUBLIC tools/scenegen)
target_link_libraries(tumble_scenegen PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen PRIVATE tumble_warnings)
add_executable(gen_scene tools/scenegen/gen_scene.cpp)
target_link_libraries(gen_scene PRIVATE tumble_scenegen tumble_warnings)

if(TUMBLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TUMBLE_BUILD_BENCHMARKS)
  add_subdirectory(tools/bench)
endif()
