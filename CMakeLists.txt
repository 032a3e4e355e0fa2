cmake_minimum_required(VERSION 3.18)
project(engine_ext_project LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Portable x86-64 code: no -march=native, so a build runs on any machine of this kind.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -g -fno-math-errno -ffp-contract=off")  # -g: symbols for perf/callgrind, no speed cost. -fno-math-errno lets sqrt inline; IEEE results are unchanged. -ffp-contract=off: no fused multiply-add where a kernel is compiled for AVX-512 (which brings FMA), so every instruction set rounds alike.

enable_testing()
add_subdirectory(engine_ext)
