cmake_minimum_required(VERSION 3.18)
project(meshcolors VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MESHCOLORS_TESTS "Build the GoogleTest suite" ON)
option(MESHCOLORS_PYTHON "Build the Python module meshcolors._core" ON)
option(MESHCOLORS_BENCHMARKS "Build the Google Benchmark microbenchmarks" OFF)
option(MESHCOLORS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MESHCOLORS_FUZZ "Build the libFuzzer harnesses tests/fuzz/fuzz_core and fuzz_image (clang only; implies ASan+UBSan)" OFF)

if(MESHCOLORS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MESHCOLORS_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # Coverage instrumentation for libFuzzer on everything, sanitizers as with MESHCOLORS_SANITIZE.
  add_compile_options(-fsanitize=fuzzer-no-link)
  set(MESHCOLORS_SANITIZE ON)
endif()

if(MESHCOLORS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Debian's interpreter, the one Blender runs on, not whatever python3 comes first on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()

find_package(Threads REQUIRED)
find_package(glm REQUIRED)
# Debian's OpenImageIOConfig.cmake insists on the command-line tools (openimageio-tools); the
# library and headers are all the core needs, so find them directly.
find_path(OIIO_INCLUDE_DIR OpenImageIO/imageio.h REQUIRED)
find_library(OIIO_LIBRARY NAMES OpenImageIO REQUIRED)
find_library(OIIO_UTIL_LIBRARY NAMES OpenImageIO_Util REQUIRED)
add_library(meshcolors_oiio INTERFACE)
target_include_directories(meshcolors_oiio INTERFACE ${OIIO_INCLUDE_DIR})
target_link_libraries(meshcolors_oiio INTERFACE ${OIIO_LIBRARY} ${OIIO_UTIL_LIBRARY})

# The core: knows nothing of Python or Blender.
file(GLOB MESHCOLORS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(meshcolors STATIC ${MESHCOLORS_SOURCES})
target_include_directories(meshcolors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
target_link_libraries(meshcolors PUBLIC Threads::Threads PRIVATE glm::glm meshcolors_oiio)
target_compile_options(meshcolors PRIVATE -Wall -Wextra)

if(MESHCOLORS_PYTHON)
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB MESHCOLORS_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp)
  pybind11_add_module(_core ${MESHCOLORS_BINDINGS})
  target_link_libraries(_core PRIVATE meshcolors)
  # Built straight into the package so `PYTHONPATH=python` works from the source tree.
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python/meshcolors)
endif()

if(MESHCOLORS_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB MESHCOLORS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(meshcolors_tests ${MESHCOLORS_TEST_SOURCES})
  target_include_directories(meshcolors_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  target_link_libraries(meshcolors_tests PRIVATE meshcolors glm::glm GTest::gtest GTest::gtest_main)
  target_compile_definitions(meshcolors_tests PRIVATE MESHCOLORS_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
  include(GoogleTest)
  gtest_discover_tests(meshcolors_tests DISCOVERY_TIMEOUT 60)
endif()

if(MESHCOLORS_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB MESHCOLORS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/micro/*.cpp)
  add_executable(meshcolors_micro ${MESHCOLORS_BENCH_SOURCES})
  target_include_directories(meshcolors_micro PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  target_link_libraries(meshcolors_micro PRIVATE meshcolors glm::glm benchmark::benchmark)
endif()

if(MESHCOLORS_FUZZ)
  # fuzz_core: mesh arrays, options and tiny images through the whole core; fuzz_image: image
  # files through the decoders and the mesh color texture's reference sampler.
  add_executable(fuzz_core ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/fuzz_core.cpp)
  target_link_libraries(fuzz_core PRIVATE meshcolors)
  target_link_options(fuzz_core PRIVATE -fsanitize=fuzzer)
  add_executable(fuzz_image ${CMAKE_CURRENT_SOURCE_DIR}/tests/fuzz/fuzz_image.cpp)
  target_link_libraries(fuzz_image PRIVATE meshcolors meshcolors_oiio)
  target_link_options(fuzz_image PRIVATE -fsanitize=fuzzer)
endif()
