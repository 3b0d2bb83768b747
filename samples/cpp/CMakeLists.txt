# Built from the release archive alone:
#   cmake -S samples/cpp -B build -DCMAKE_PREFIX_PATH=/path/to/quaver-<version>-<target>
cmake_minimum_required(VERSION 3.16)
project(quaver_sample_cpp CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(quaver 0.1 REQUIRED CONFIG)
find_package(Threads REQUIRED)
add_executable(quaver_crowd main.cpp)
target_link_libraries(quaver_crowd PRIVATE quaver::quaver Threads::Threads)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(quaver_crowd PRIVATE LINKER:--gc-sections)
endif()
