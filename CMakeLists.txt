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

# Precompiled headers (compile time; CI's 2-core run has a 30-minute budget): every
# translation unit parses 150k-250k lines of Eigen, standard library, nlohmann/json,
# cpp-httplib and GoogleTest headers, about half of its compile time (syntax-only vs -O1
# with the sanitizers, server/http_server.cc 8.7 of 22.8 CPU-s). Each target precompiles
# the ones its files use once (MOGRAPH_PCH_* below, force-included into its files).
# scripts/test.sh turns it on for its ASan + UBSan build; off by default (the Release
# build with it is not measured yet). ccache caches these compiles only with the
# sloppiness its manual asks for PCH, set here when ccache is the launcher.
option(MOGRAPH_PCH "Precompile the third-party headers each target uses" OFF)
if(MOGRAPH_PCH AND CMAKE_CXX_COMPILER_LAUNCHER MATCHES "ccache" AND NOT CMAKE_CXX_COMPILER_LAUNCHER MATCHES "SLOPPINESS")
  set(CMAKE_CXX_COMPILER_LAUNCHER env CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost REQUIRED COMPONENTS graph)
find_package(flann REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)  # oneTBB (libtbb-dev): graph/parallel.h
find_package(fmt REQUIRED)  # libfmt-dev: core/format.h and every message's numbers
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

# The headers each target's files include, most of them through core/ (Eigen), api/
# (nlohmann/json) and server/ (cpp-httplib) headers: mograph_pch(TARGET LIST...).
if(MOGRAPH_PCH)
  set(MOGRAPH_PCH_CORE <algorithm> <atomic> <cmath> <functional> <memory> <optional> <sstream> <string>
      <unordered_map> <vector> <Eigen/Core> <Eigen/Geometry> <Eigen/SVD>)
  set(MOGRAPH_PCH_GRAPH ${MOGRAPH_PCH_CORE} <map> <mutex>)
  set(MOGRAPH_PCH_API ${MOGRAPH_PCH_GRAPH} <filesystem> <nlohmann/json.hpp>)
  set(MOGRAPH_PCH_SERVER ${MOGRAPH_PCH_API} <chrono> <condition_variable> <thread> <httplib.h>)
  set(MOGRAPH_PCH_TEST <filesystem> <map> <random> <set> <gtest/gtest.h>)
  function(mograph_pch target)
    if(TARGET ${target})
      list(REMOVE_DUPLICATES ARGN)
      target_precompile_headers(${target} PRIVATE ${ARGN})
    endif()
  endfunction()
  mograph_pch(mograph_core ${MOGRAPH_PCH_CORE})
  mograph_pch(mograph_graph ${MOGRAPH_PCH_GRAPH})
  mograph_pch(mograph_api ${MOGRAPH_PCH_API})
  mograph_pch(mograph_server ${MOGRAPH_PCH_SERVER})
  set_source_files_properties(${CMAKE_BINARY_DIR}/server/web_page_data.cc TARGET_DIRECTORY mograph_server
                              PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  mograph_pch(mograph ${MOGRAPH_PCH_API} <fstream> <iostream> <CLI/CLI.hpp>)
  mograph_pch(mograph_core_tests ${MOGRAPH_PCH_CORE} ${MOGRAPH_PCH_TEST})
  mograph_pch(mograph_graph_tests ${MOGRAPH_PCH_GRAPH} ${MOGRAPH_PCH_TEST})
  mograph_pch(mograph_quality_tests ${MOGRAPH_PCH_GRAPH} ${MOGRAPH_PCH_TEST})
  foreach(target mograph_api_tests mograph_tools_tests mograph_interop_tests)
    mograph_pch(${target} ${MOGRAPH_PCH_API} ${MOGRAPH_PCH_TEST})
  endforeach()
  foreach(target mograph_server_tests mograph_hostile_tests)
    mograph_pch(${target} ${MOGRAPH_PCH_SERVER} ${MOGRAPH_PCH_TEST} <regex>)
  endforeach()
endif()
if(MOGRAPH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MOGRAPH_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
