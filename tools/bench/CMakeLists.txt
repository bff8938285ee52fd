find_package(benchmark REQUIRED)

# One Google Benchmark binary per tools/bench/bench_*.cpp.
file(GLOB TUMBLE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${TUMBLE_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE tumble tumble_warnings tumble_scenegen benchmark::benchmark)
endforeach()

# soak: long runs watched for non-finite states, energy drift and memory growth (issue 16).
add_executable(soak soak.cpp)
target_link_libraries(soak PRIVATE tumble tumble_warnings)
target_compile_definitions(soak PRIVATE TUMBLE_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes")
if(TUMBLE_BUILD_TESTS)
  add_test(NAME soak_quick COMMAND soak --quick)  # a few seconds; the full soak is by hand
  set_tests_properties(soak_quick PROPERTIES TIMEOUT 300 ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# compare_engines: Tumble side by side with Bullet's own dynamics (btDiscreteDynamicsWorld,
# double precision) and, when Debian's libmujoco-dev is installed, MuJoCo (docs/benchmarks.md).
# BulletDynamics and MuJoCo are linked into this tool only, never into the product.
find_library(BULLET_DYNAMICS_LIBRARY BulletDynamics-float64)
if(BULLET_DYNAMICS_LIBRARY)
  add_executable(compare_engines compare_engines.cpp compare_tumble.cpp compare_bullet.cpp)
  target_link_libraries(compare_engines PRIVATE tumble tumble_warnings tumble_bullet tumble_scenegen
                                                ${BULLET_DYNAMICS_LIBRARY})
  target_compile_definitions(compare_engines PRIVATE
                             TUMBLE_COMPARE_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
  # Debian 12's mujoco::mujoco names a non-existent include directory (/usr/include/libqhull_r/),
  # which CMake rejects at generation time: take the library and header from the package's
  # location instead of linking the imported target.
  find_package(mujoco QUIET)
  if(mujoco_FOUND)
    find_library(MUJOCO_LIBRARY mujoco)
    find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
  endif()
  if(mujoco_FOUND AND MUJOCO_LIBRARY AND MUJOCO_INCLUDE_DIR)
    target_sources(compare_engines PRIVATE compare_mujoco.cpp)
    target_include_directories(compare_engines SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
    target_link_libraries(compare_engines PRIVATE ${MUJOCO_LIBRARY})
    target_compile_definitions(compare_engines PRIVATE TUMBLE_COMPARE_MUJOCO)
  endif()
  if(TUMBLE_BUILD_TESTS)
    # Smoke test: every scene and engine for 0.1 s at two steps (a few seconds).
    add_test(NAME compare_engines_quick COMMAND compare_engines --quick)
    set_tests_properties(compare_engines_quick PROPERTIES TIMEOUT 60 ENVIRONMENT OMP_NUM_THREADS=1)
  endif()
endif()
