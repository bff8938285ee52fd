# A program that uses an installed Tumble:
#   cmake --install build --prefix /opt/tumble
#   cmake -S examples/cpp -B /tmp/app -DCMAKE_PREFIX_PATH=/opt/tumble && cmake --build /tmp/app
#   /tmp/app/drop_and_print scenes/free_fall.json
#   /tmp/app/build_in_code
cmake_minimum_required(VERSION 3.25)
project(tumble_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(tumble 0.1 REQUIRED)
add_executable(drop_and_print main.cpp)
target_link_libraries(drop_and_print PRIVATE tumble::tumble)
add_executable(build_in_code build_in_code.cpp)
target_link_libraries(build_in_code PRIVATE tumble::tumble)
