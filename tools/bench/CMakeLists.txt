find_package(benchmark REQUIRED)

# One Google Benchmark binary per tools/bench/bench_*.cpp.
file(GLOB TUMBLE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${TUMBLE_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE tumble tumble_warnings benchmark::benchmark)
endforeach()
