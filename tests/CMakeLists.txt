find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/<room>/*.cpp joins one test binary; gtest_discover_tests makes each TEST a CTest
# test. Test data lives in tests/data/ (copied from ../shared where it comes from there).
file(GLOB_RECURSE TUMBLE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
list(FILTER TUMBLE_TEST_SOURCES EXCLUDE REGEX "/tests/fuzz/")  # its own binary (tools/fuzz)
add_executable(tumble_tests ${TUMBLE_TEST_SOURCES})
target_link_libraries(tumble_tests PRIVATE tumble tumble_warnings GTest::gtest GTest::gtest_main
                                           CHOLMOD::CHOLMOD tumble_bullet nlohmann_json::nlohmann_json
                                           tumble_scenegen TinyGLTF::TinyGLTF ZLIB::ZLIB
                                           OpenMP::OpenMP_CXX)
target_compile_definitions(tumble_tests PRIVATE
  TUMBLE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  TUMBLE_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes"
  TUMBLE_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs"
  TUMBLE_CLI_PATH="$<TARGET_FILE:tumble_cli>")
add_dependencies(tumble_tests tumble_cli gen_scene)
gtest_discover_tests(tumble_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")

# The Python bindings' pytest suite (tests/python), under the interpreter the bindings were built
# for, with the built package first on the path.
if(TUMBLE_BUILD_PYTHON)
  add_test(NAME python_bindings
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_bindings PROPERTIES ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;TUMBLE_CLI=$<TARGET_FILE:tumble_cli>;TUMBLE_GEN_SCENE=$<TARGET_FILE:gen_scene>;TUMBLE_SCENES=${PROJECT_SOURCE_DIR}/scenes;OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
  add_dependencies(tumble_tests tumble_python gen_scene)
endif()

# `tumble view` and `tumble export --gltf` in Debian's chromium, headless, driven by puppeteer-core
# from tools/web (tests/viewer/viewer_browser.mjs says what it checks).
if(TUMBLE_BUILD_VIEWER)
  find_program(TUMBLE_NODE node REQUIRED)
  add_test(NAME viewer_browser COMMAND ${TUMBLE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_browser.mjs)
  set_tests_properties(viewer_browser PROPERTIES TIMEOUT 300 ENVIRONMENT
    "TUMBLE_CLI=$<TARGET_FILE:tumble_cli>;TUMBLE_GEN_SCENE=$<TARGET_FILE:gen_scene>;TUMBLE_SCENES=${PROJECT_SOURCE_DIR}/scenes;TUMBLE_WEB=${PROJECT_SOURCE_DIR}/tools/web;TUMBLE_WORK=${CMAKE_BINARY_DIR}/viewer-test;OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
endif()

# cmake --install, then a consumer project (examples/cpp) with find_package(tumble).
add_test(NAME install_and_consume
         COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_BINARY_DIR}/install-test
                 "-DPYTHON=$<$<BOOL:${TUMBLE_BUILD_PYTHON}>:${Python3_EXECUTABLE}>"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/consume.cmake)

# The Slurm executor on a single-node cluster the test starts itself (root only: skipped, exit 77,
# for other users).
add_test(NAME sweep_slurm
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep/slurm_sweep_test.sh $<TARGET_FILE:tumble_cli>
                 ${PROJECT_SOURCE_DIR}/scenes ${CMAKE_BINARY_DIR}/sweep-slurm-test)
set_tests_properties(sweep_slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
