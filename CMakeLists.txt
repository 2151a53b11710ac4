cmake_minimum_required(VERSION 3.22)
project(phri VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# The git commit phri is built from (PHRI_COMMIT), recorded in every job's provenance
# (docs/api.md#job-provenance): `git rev-parse --short HEAD` when CMake configures, with "-dirty"
# when tracked files then differ from it, "unknown" outside a git checkout. A new commit or
# checkout makes the next build configure again; edits alone do not, so "-dirty" is as of the
# last configure.
set(PHRI_COMMIT "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short HEAD
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} RESULT_VARIABLE git_failed
                  OUTPUT_VARIABLE git_commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT git_failed AND git_commit)
    set(PHRI_COMMIT ${git_commit})
    execute_process(COMMAND ${GIT_EXECUTABLE} diff --quiet HEAD --
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} RESULT_VARIABLE git_dirty ERROR_QUIET)
    if(git_dirty EQUAL 1)
      string(APPEND PHRI_COMMIT "-dirty")
    endif()
    # HEAD and the branch it names: a commit or a checkout changes one of them.
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --git-path HEAD --symbolic-full-name HEAD
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                    OUTPUT_VARIABLE git_head OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    string(REPLACE "\n" ";" git_head "${git_head}")
    list(GET git_head 0 git_head_file)
    set(git_watch ${git_head_file})
    list(LENGTH git_head git_head_parts)
    if(git_head_parts GREATER 1)
      list(GET git_head 1 git_ref)
      execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --git-path ${git_ref}
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                      OUTPUT_VARIABLE git_ref_file OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      list(APPEND git_watch ${git_ref_file})
    endif()
    foreach(f ${git_watch})
      get_filename_component(f ${f} ABSOLUTE BASE_DIR ${PROJECT_SOURCE_DIR})
      if(EXISTS ${f})
        set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
      endif()
    endforeach()
  endif()
endif()
message(STATUS "phri commit: ${PHRI_COMMIT}")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(PHRI_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PHRI_NATIVE "Tune for the build machine (-march=native)" ON)
set(PHRI_MARCH "" CACHE STRING "Explicit -march value (overrides PHRI_NATIVE), e.g. x86-64-v3")

add_compile_options(-Wall -Wextra -Werror)
# GCC 12 reports false -W(maybe-)uninitialized inside its own AVX-512 intrinsics when Eigen's
# kernels are inlined. Everywhere these warnings stay visible but not fatal; the targets that
# compile those kernels (the engine, its tests, the microbenchmarks) leave them out with
# target_compile_options(<target> PRIVATE ${PHRI_EIGEN_KERNEL_WARNINGS}): there they are never
# about phri's code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-error=maybe-uninitialized -Wno-error=uninitialized)
  set(PHRI_EIGEN_KERNEL_WARNINGS -Wno-maybe-uninitialized -Wno-uninitialized)
endif()
if(PHRI_MARCH)
  add_compile_options(-march=${PHRI_MARCH})
elseif(PHRI_NATIVE)
  add_compile_options(-march=native)
endif()
if(PHRI_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer targets (tests/fuzz, scripts/fuzz.sh): every library gets coverage instrumentation
# and ASan+UBSan; the targets link libFuzzer's main.
option(PHRI_FUZZ "Build the libFuzzer targets under tests/fuzz (clang only)" OFF)
if(PHRI_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PHRI_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBARCHIVE REQUIRED IMPORTED_TARGET libarchive)
find_package(Threads REQUIRED)
# oneDNN (Debian's libdnnl-dev) for the engine's matrix products. Found directly rather than
# through its CMake package, which asks for OpenCL headers that its CPU use never needs; its
# OpenMP runtime (libgomp) is linked too, since the engine sets that runtime's thread count.
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp REQUIRED)
find_library(DNNL_LIBRARY dnnl REQUIRED)
find_library(GOMP_LIBRARY NAMES gomp libgomp.so.1 REQUIRED)
add_library(phri_dnnl INTERFACE)
target_link_libraries(phri_dnnl INTERFACE ${DNNL_LIBRARY} ${GOMP_LIBRARY})

enable_testing()
include(GoogleTest)

add_subdirectory(engine)
add_subdirectory(server)
add_subdirectory(tests)
add_subdirectory(benchmarks)
