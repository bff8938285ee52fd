# The installed package, consumed as a user would (CTest: install_and_consume). Installs the build
# tree into a scratch prefix, configures and builds examples/cpp against it with find_package,
# runs it on free fall (checked against the closed form), and imports the installed Python
# package. Variables: BUILD, SOURCE, WORK, PYTHON (empty without the bindings).
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT code EQUAL 0)
    message(FATAL_ERROR "failed (${code}): ${ARGV}\n${out}\n${err}")
  endif()
  set(output "${out}" PARENT_SCOPE)
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
foreach(file bin/tumble lib/libtumble.a include/tumble/so3.hpp lib/cmake/tumble/tumbleConfig.cmake)
  if(NOT EXISTS ${WORK}/prefix/${file})
    message(FATAL_ERROR "not installed: ${file}")
  endif()
endforeach()
# Every installed header compiles on its own against the install tree: no public header
# includes an internal one (src/) or depends on being included after another.
file(GLOB_RECURSE headers RELATIVE ${WORK}/prefix/include ${WORK}/prefix/include/tumble/*.hpp)
list(LENGTH headers header_count)
if(header_count LESS 20)
  message(FATAL_ERROR "expected the public headers under include/tumble, found ${header_count}")
endif()
set(units "")
foreach(header ${headers})
  string(MAKE_C_IDENTIFIER ${header} unit)
  file(WRITE ${WORK}/headers/${unit}.cpp "#include \"${header}\"\n")
  list(APPEND units ${unit}.cpp)
endforeach()
file(WRITE ${WORK}/headers/CMakeLists.txt
     "cmake_minimum_required(VERSION 3.25)\nproject(headers CXX)\nset(CMAKE_CXX_STANDARD 20)\n"
     "find_package(tumble REQUIRED)\nadd_library(headers OBJECT ${units})\n"
     "target_link_libraries(headers PRIVATE tumble::tumble)\n")
run(${CMAKE_COMMAND} -S ${WORK}/headers -B ${WORK}/headers/build -DCMAKE_PREFIX_PATH=${WORK}/prefix)
run(${CMAKE_COMMAND} --build ${WORK}/headers/build -j 2)
message(STATUS "${header_count} installed headers compile on their own")
run(${CMAKE_COMMAND} -S ${SOURCE}/examples/cpp -B ${WORK}/app -DCMAKE_PREFIX_PATH=${WORK}/prefix
    -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${WORK}/app -j 2)
run(${WORK}/app/drop_and_print ${SOURCE}/scenes/free_fall.json)
message(STATUS "${output}")
string(REGEX MATCH "[^\n]+\n$" last "${output}")
string(STRIP "${last}" last)
run(${WORK}/app/build_in_code)
# The box built in code rests on the ground: its centre at its half size (0.1 m) plus the
# barrier's resting gap (below 1 mm, the activation distance).
string(REGEX MATCH "box z = ([0-9.]+) m" matched "${output}")
if(NOT matched OR CMAKE_MATCH_1 LESS 0.1 OR CMAKE_MATCH_1 GREATER 0.101)
  message(FATAL_ERROR "build_in_code: expected the box resting at 0.1-0.101 m, got: ${output}")
endif()
message(STATUS "build_in_code: ${output}")
run(${WORK}/prefix/bin/tumble check ${SOURCE}/scenes/free_fall.json)
# The installed Python package, and the program's last line against free fall's closed form
# (implicit Euler: v_n = v_0 + n h g exactly, so the kinetic energy is ½ m |v_n|²).
if(PYTHON)
  set(ENV{PYTHONPATH} ${WORK}/prefix/lib/python3/dist-packages)
  run(${PYTHON} ${SOURCE}/tests/install/check_free_fall.py ${SOURCE}/scenes/free_fall.json
      "${last}")
  message(STATUS "python: ${output}")
endif()
