cmake_minimum_required(VERSION 3.18)
project(hdpv VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HDPV_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HDPV_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HDPV_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(HDPV_TSAN "Build with ThreadSanitizer (not with HDPV_SANITIZE)" OFF)
option(HDPV_FUZZ "Build the libFuzzer targets in fuzz/ (clang; ASan + UBSan)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

add_compile_options(-Wall -Wextra)
if(HDPV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HDPV_TSAN)
  if(HDPV_SANITIZE OR HDPV_FUZZ)
    message(FATAL_ERROR "HDPV_TSAN cannot be combined with HDPV_SANITIZE or HDPV_FUZZ")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(HDPV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HDPV_FUZZ needs clang (libFuzzer): CC=clang CXX=clang++ cmake -DHDPV_FUZZ=ON ...")
  endif()
  # Every library gets coverage feedback; only the fuzz targets link libFuzzer's main().
  # UB aborts so that libFuzzer sees it as a crash.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- third-party (Debian 12 packages only; see scripts/install-deps.sh) -----
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(Ceres 2.1 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
# Only the PCL components we use: 'io' would drag in VTK and MPI.
find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree filters)
find_package(Threads REQUIRED)

include(cmake/HdpvHelpers.cmake)

if(HDPV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

# Layers, bottom to top. A layer links only layers listed before it.
set(HDPV_LAYERS core geometry io depth features optim mapping tracking loop eval sim pipeline)
foreach(layer IN LISTS HDPV_LAYERS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${layer}/CMakeLists.txt)
    add_subdirectory(src/${layer})
  endif()
endforeach()

add_subdirectory(apps)

# `cmake --install build --prefix P`: the tools in P/bin, their data in
# P/share/hdpv, where core::DataDir() finds it from P/bin/..
install(DIRECTORY data/models data/vocab data/calib data/textures DESTINATION share/hdpv)
install(PROGRAMS tools/ablation.py DESTINATION bin RENAME hdpv_ablation)
install(DIRECTORY config/ DESTINATION share/hdpv/config FILES_MATCHING PATTERN "*.yaml")

if(HDPV_BUILD_TESTS)
  foreach(layer IN LISTS HDPV_LAYERS)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/${layer}/CMakeLists.txt)
      add_subdirectory(tests/${layer})
    endif()
  endforeach()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/e2e/CMakeLists.txt)
    add_subdirectory(tests/e2e)
  endif()
endif()

if(HDPV_FUZZ)
  add_subdirectory(fuzz)
endif()

if(HDPV_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
