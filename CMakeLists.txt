cmake_minimum_required(VERSION 3.18)
project(adfield VERSION 0.1.0 LANGUAGES CXX)

option(ADFIELD_WERROR "Treat compiler warnings as errors" OFF)
option(ADFIELD_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ADFIELD_BUILD_TESTS "Build the Catch2 test suite" ON)
option(ADFIELD_BUILD_BENCH "Build the benchmarks under bench/" ON)
# LibTorch is not instrumented, and ASan reports its allocations as false positives; the
# sanitizer build therefore leaves dqn-train and its tests out by default.
if(ADFIELD_SANITIZE)
  set(_torch_default OFF)
else()
  set(_torch_default ON)
endif()
option(ADFIELD_WITH_TORCH "Build dqn-train and bench/dqn (LibTorch)" ${_torch_default})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# One warning set and one sanitizer switch for every target, carried by interface targets
# rather than directory-wide flags.
add_library(adfield_options INTERFACE)
add_library(adfield::options ALIAS adfield_options)
target_compile_features(adfield_options INTERFACE cxx_std_17)
target_compile_options(adfield_options INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${ADFIELD_WERROR}>:-Werror>)
if(ADFIELD_SANITIZE)
  # GCC 12 reports false maybe-uninitialized warnings inside libstdc++'s <regex> (used by Catch2)
  # when instrumented; the non-sanitized build keeps the warning.
  target_compile_options(adfield_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined -Wno-maybe-uninitialized)
  target_link_options(adfield_options INTERFACE -fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS CXX)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
if(ADFIELD_WITH_TORCH)
  find_package(Torch REQUIRED)
  # oneDNN comes with Debian's libtorch; its headers are libdnnl-dev (scripts/setup-deps.sh).
  find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.h)
  find_library(DNNL_LIBRARY dnnl)
  if(NOT DNNL_INCLUDE_DIR OR NOT DNNL_LIBRARY)
    message(FATAL_ERROR "oneDNN not found: install libdnnl-dev (scripts/setup-deps.sh), or configure with -DADFIELD_WITH_TORCH=OFF")
  endif()
endif()

add_subdirectory(lib)
add_subdirectory(tools)

if(ADFIELD_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(ADFIELD_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
