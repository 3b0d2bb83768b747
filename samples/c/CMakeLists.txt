# Built from the release archive alone:
#   cmake -S samples/c -B build -DCMAKE_PREFIX_PATH=/path/to/quaver-<version>-<target>
cmake_minimum_required(VERSION 3.16)
project(quaver_sample_c C)
set(CMAKE_C_STANDARD 11)
find_package(quaver 0.1 REQUIRED CONFIG)
add_executable(quaver_obj main.c)
target_link_libraries(quaver_obj PRIVATE quaver::quaver)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  # The archive carries core and libm objects whole; drop what is not called.
  target_link_options(quaver_obj PRIVATE LINKER:--gc-sections)
endif()
