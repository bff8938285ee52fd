find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/<room>/*.cpp joins one test binary; gtest_discover_tests makes each TEST a CTest
# test. Test data lives in tests/data/ (copied from ../shared where it comes from there).
file(GLOB_RECURSE TUMBLE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_executable(tumble_tests ${TUMBLE_TEST_SOURCES})
target_link_libraries(tumble_tests PRIVATE tumble tumble_warnings GTest::gtest GTest::gtest_main
                                           CHOLMOD::CHOLMOD tumble_bullet nlohmann_json::nlohmann_json
                                           tumble_scenegen)
target_compile_definitions(tumble_tests PRIVATE
  TUMBLE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  TUMBLE_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes"
  TUMBLE_CLI_PATH="$<TARGET_FILE:tumble_cli>")
add_dependencies(tumble_tests tumble_cli)
gtest_discover_tests(tumble_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
