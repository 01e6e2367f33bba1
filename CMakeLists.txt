cmake_minimum_required(VERSION 3.22)
project(mograph VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(MOGRAPH_NATIVE "Tune for this CPU (-march=native); benchmarks only, not portable" OFF)
option(MOGRAPH_WERROR "Treat warnings as errors" OFF)
option(MOGRAPH_SANITIZE "Build with ASan + UBSan" OFF)
option(MOGRAPH_BUILD_TESTS "Build the GoogleTest suites" ON)
option(MOGRAPH_BUILD_BENCH "Build the Google Benchmark programs" OFF)
option(MOGRAPH_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)

add_compile_options(-Wall -Wextra)
if(MOGRAPH_WERROR)
  add_compile_options(-Werror)
endif()
if(MOGRAPH_NATIVE)
  add_compile_options(-march=native)
else()
  # Portable default: x86-64-v2 runs on any x86-64 CPU of the last ~12 years.
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    add_compile_options(-march=x86-64-v2)
  endif()
endif()
if(MOGRAPH_SANITIZE)
  # ASan + UBSan, every UBSan check but GCC's pointer checks (null, alignment, vptr): with
  # any of them on, GCC instruments every member access and the compile takes 2x as long
  # (tests/graph/synthesis_test.cc at -O1: 25-34 s vs 12-15 s). ASan reports a null
  # dereference itself (SEGV on unknown address); x86 loads have no alignment fault.
  # Any UBSan finding stops the test (-fno-sanitize-recover).
  set(MOGRAPH_SANITIZERS -fsanitize=address,undefined -fno-sanitize=null,alignment,vptr
      -fno-sanitize-recover=undefined)
  add_compile_options(${MOGRAPH_SANITIZERS} -fno-omit-frame-pointer)
  add_link_options(${MOGRAPH_SANITIZERS})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost REQUIRED COMPONENTS graph)
find_package(flann REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)  # oneTBB (libtbb-dev): graph/parallel.h
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# Libraries, one per folder; dependencies point one way: core <- graph <- api <- server.
add_subdirectory(core)
add_subdirectory(graph)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(tools)

if(MOGRAPH_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MOGRAPH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MOGRAPH_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
