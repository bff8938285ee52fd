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
option(TUMBLE_BUILD_PYTHON "Build the Python bindings (pybind11) into build/python/tumble" ON)
option(TUMBLE_BUILD_VIEWER "Build the page of tumble view (needs tools/web/node_modules: tools/setup) and its browser test" ON)
option(TUMBLE_SANITIZE "Build everything with AddressSanitizer and UBSan (tools/test --sanitize)" OFF)
option(TUMBLE_ASSERTIONS "TUMBLE_ASSERT invariant checks (include/tumble/assert.hpp); default: on with the tests" ${TUMBLE_BUILD_TESTS})
option(TUMBLE_FUZZ "Build the scene-reader fuzz target with libFuzzer, ASan and UBSan (clang; tools/fuzz)" OFF)
if(TUMBLE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TUMBLE_FUZZ needs clang (libFuzzer): CXX=clang++-14 (tools/fuzz)")
  endif()
  # Every target instrumented for coverage; only fuzz_scene links libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TUMBLE_SANITIZE)
  # Every target, so that the library, the CLI and the tests agree; UBSan stops at the first
  # report, so that a finding fails the test that triggered it.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Dependencies: all from Debian packages (tools/setup installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CHOLMOD REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(PkgConfig REQUIRED)
# The parallel loops of a step (include/tumble/threads.hpp): GCC's libgomp.
find_package(OpenMP REQUIRED COMPONENTS CXX)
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
list(FILTER TUMBLE_SOURCES EXCLUDE REGEX "/src/(cli|python)/")
add_library(tumble STATIC ${TUMBLE_SOURCES})
add_library(tumble::tumble ALIAS tumble)
# Position independent, so that the Python module (a shared object) can link it.
set_target_properties(tumble PROPERTIES POSITION_INDEPENDENT_CODE ON)
# include/ holds the public headers (installed); src/ the internal ones (collision's mid-phase and
# primitive pairs, the solver's kink and constraint-space steps), seen by the library, the tests
# and the tools built here, never by an installed consumer.
target_include_directories(tumble PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                         $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>
                                         $<INSTALL_INTERFACE:include>)
target_link_libraries(tumble
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE tumble_warnings CHOLMOD::CHOLMOD tinyobjloader::tinyobjloader
          tumble_bullet OpenMP::OpenMP_CXX)
target_compile_definitions(tumble PUBLIC TUMBLE_VERSION="${PROJECT_VERSION}")
# Only the loops of math/parallel.hpp run in parallel: Eigen would otherwise spread its own large
# products over OpenMP threads too (its blocking, not ours, deciding their order).
target_compile_definitions(tumble PRIVATE EIGEN_DONT_PARALLELIZE)
if(TUMBLE_SANITIZE OR TUMBLE_FUZZ)
  # An instrumented library needs its consumers (an installed package's too) compiled and linked
  # alike: the sanitizer runtimes, and Eigen's allocation, which differs under AddressSanitizer
  # (an uninstrumented consumer freed the library's Eigen vectors with the wrong free:
  # install_and_consume under tools/test --sanitize).
  target_compile_options(tumble INTERFACE -fsanitize=address,undefined)
  target_link_options(tumble INTERFACE -fsanitize=address,undefined)
endif()
if(TUMBLE_ASSERTIONS)
  # This build's code and tests only: an installed package's consumers decide for themselves.
  target_compile_definitions(tumble PUBLIC $<BUILD_INTERFACE:TUMBLE_ASSERTIONS>)
endif()

# The page of `tumble view`: src/viewer/viewer.js bundled with three.js by esbuild (both from
# tools/web/node_modules, which tools/setup fills with `npm ci`), then built into the CLI.
# bin/esbuild is a node script or, once its install script has run, the native binary itself.
set(TUMBLE_VIEWER_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/viewer/viewer_assets.cpp)
if(TUMBLE_BUILD_VIEWER)
  set(TUMBLE_WEB_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tools/web)
  set(TUMBLE_ESBUILD ${TUMBLE_WEB_DIR}/node_modules/esbuild/bin/esbuild)
  if(NOT EXISTS ${TUMBLE_ESBUILD} OR NOT EXISTS ${TUMBLE_WEB_DIR}/node_modules/three/package.json)
    message(FATAL_ERROR "tools/web/node_modules lacks esbuild or three: run tools/setup "
                        "(or `npm ci` in tools/web)")
  endif()
  set(TUMBLE_VIEWER_BUNDLE ${CMAKE_CURRENT_BINARY_DIR}/viewer/viewer.bundle.js)
  add_custom_command(
    OUTPUT ${TUMBLE_VIEWER_BUNDLE}
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=${TUMBLE_WEB_DIR}/node_modules
            ${TUMBLE_ESBUILD} ${CMAKE_CURRENT_SOURCE_DIR}/src/viewer/viewer.js
            --bundle --format=iife --minify --target=es2020 --log-level=warning
            --outfile=${TUMBLE_VIEWER_BUNDLE}
    DEPENDS src/viewer/viewer.js ${TUMBLE_WEB_DIR}/package-lock.json
    COMMENT "Bundling the viewer's script with three.js (esbuild)")
  add_custom_command(
    OUTPUT ${TUMBLE_VIEWER_ASSETS}
    COMMAND ${CMAKE_COMMAND} -DTEMPLATE=${CMAKE_CURRENT_SOURCE_DIR}/src/viewer/viewer.html
            -DSCRIPT=${TUMBLE_VIEWER_BUNDLE} -DOUTPUT=${TUMBLE_VIEWER_ASSETS}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_viewer.cmake
    DEPENDS src/viewer/viewer.html ${TUMBLE_VIEWER_BUNDLE} cmake/embed_viewer.cmake)
else()
  # Without the page `tumble view` says so (exit code 1); `tumble export --gltf` still works.
  file(WRITE ${TUMBLE_VIEWER_ASSETS}
       "#include \"viewer_assets.hpp\"\nnamespace tumble::cli {\n"
       "const std::string_view kViewerTemplate;\nconst std::string_view kViewerScript;\n}\n")
endif()

# glTF export (tumble export --gltf): Debian's tinygltf; the page's trajectory is deflated (zlib).
find_package(TinyGLTF REQUIRED)
find_package(ZLIB REQUIRED)

file(GLOB TUMBLE_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(tumble_cli ${TUMBLE_CLI_SOURCES} ${TUMBLE_VIEWER_ASSETS})
set_target_properties(tumble_cli PROPERTIES OUTPUT_NAME tumble)
target_include_directories(tumble_cli PRIVATE src/cli)
target_link_libraries(tumble_cli PRIVATE tumble tumble_warnings CLI11::CLI11 nlohmann_json::nlohmann_json
                                         TinyGLTF::TinyGLTF ZLIB::ZLIB)

# Random scenes with fixed seeds for the tests and benchmarks, and the gen_scene tool.
add_library(tumble_scenegen STATIC tools/scenegen/random_scenes.cpp)
target_include_directories(tumble_scenegen PUBLIC tools/scenegen)
target_link_libraries(tumble_scenegen PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen PRIVATE tumble_warnings)
add_executable(gen_scene tools/scenegen/gen_scene.cpp)
target_link_libraries(gen_scene PRIVATE tumble_scenegen tumble_warnings)

# Python bindings: Debian's interpreter and its numpy/pybind11 (the first python3 on PATH may be
# another one without them; docs/python.md).
if(TUMBLE_BUILD_PYTHON)
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.10 CONFIG REQUIRED)
  pybind11_add_module(tumble_python src/python/module.cpp)
  set_target_properties(tumble_python PROPERTIES OUTPUT_NAME _tumble
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/tumble)
  target_link_libraries(tumble_python PRIVATE tumble tumble_warnings)
  configure_file(src/python/tumble/__init__.py ${CMAKE_BINARY_DIR}/python/tumble/__init__.py
                 COPYONLY)
endif()

# cmake --install: the library and its headers, the CLI, the CMake package (tumble::tumble) and
# the Python package.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(TUMBLE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/tumble)
install(TARGETS tumble tumble_bullet tumble_warnings EXPORT tumbleTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS tumble_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT tumbleTargets NAMESPACE tumble:: DESTINATION ${TUMBLE_CMAKE_DIR})
configure_package_config_file(cmake/tumbleConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/tumbleConfig.cmake
                              INSTALL_DESTINATION ${TUMBLE_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/tumbleConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/tumbleConfig.cmake ${CMAKE_BINARY_DIR}/tumbleConfigVersion.cmake
              cmake/FindCHOLMOD.cmake
        DESTINATION ${TUMBLE_CMAKE_DIR})
if(TUMBLE_BUILD_PYTHON)
  set(TUMBLE_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
      "Where cmake --install puts the Python package tumble (relative to the prefix)")
  install(TARGETS tumble_python LIBRARY DESTINATION ${TUMBLE_PYTHON_INSTALL_DIR}/tumble)
  install(FILES src/python/tumble/__init__.py DESTINATION ${TUMBLE_PYTHON_INSTALL_DIR}/tumble)
endif()

if(TUMBLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TUMBLE_BUILD_BENCHMARKS)
  add_subdirectory(tools/bench)
endif()
if(TUMBLE_FUZZ)
  add_executable(fuzz_scene tests/fuzz/fuzz_scene.cpp)
  target_link_libraries(fuzz_scene PRIVATE tumble tumble_warnings)
  target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_scene PRIVATE
                             TUMBLE_SCENES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenes")
endif()
