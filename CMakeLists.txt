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
# OFF: the build for Blender. No OpenImageIO (inside Blender the pixels come from foreach_get and
# Blender saves the images); the file entry points (Image.read, MCT.write, read_texture) raise
# IOError "built without OpenImageIO; ...".
option(MESHCOLORS_OIIO "Read and write image files with OpenImageIO" ON)
# ON: libstdc++ and libgcc linked into _core statically (their symbols hidden), so the module needs
# nothing beyond glibc: what a manylinux wheel for Blender's own Python may link.
option(MESHCOLORS_STATIC_RUNTIME "Link libstdc++ and libgcc statically into _core" OFF)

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

# Debian's interpreter, the one Blender runs on, not whatever python3 comes first on PATH
# (pip / scikit-build-core pass the interpreter that builds the wheel).
if(NOT SKBUILD AND NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()

find_package(Threads REQUIRED)
find_package(glm REQUIRED)
add_library(meshcolors_oiio INTERFACE)
if(MESHCOLORS_OIIO)
  # Debian's OpenImageIOConfig.cmake insists on the command-line tools (openimageio-tools); the
  # library and headers are all the core needs, so find them directly.
  find_path(OIIO_INCLUDE_DIR OpenImageIO/imageio.h REQUIRED)
  find_library(OIIO_LIBRARY NAMES OpenImageIO REQUIRED)
  find_library(OIIO_UTIL_LIBRARY NAMES OpenImageIO_Util REQUIRED)
  target_include_directories(meshcolors_oiio INTERFACE ${OIIO_INCLUDE_DIR})
  target_link_libraries(meshcolors_oiio INTERFACE ${OIIO_LIBRARY} ${OIIO_UTIL_LIBRARY})
  target_compile_definitions(meshcolors_oiio INTERFACE MESHCOLORS_HAVE_OIIO=1)
  # zlib (OpenImageIO depends on it already): the PNG writer's parallel deflate (png_encode.cpp)
  find_package(ZLIB REQUIRED)
  target_link_libraries(meshcolors_oiio INTERFACE ZLIB::ZLIB)
else()
  target_compile_definitions(meshcolors_oiio INTERFACE MESHCOLORS_HAVE_OIIO=0)
endif()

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
  if(SKBUILD)
    # Wheels: pybind11 from PyPI (>= 2.12 supports numpy 1 and 2: Blender 4.5 ships numpy 1.26,
    # later ones numpy 2).
    find_package(pybind11 2.12 CONFIG REQUIRED)
  else()
    find_package(pybind11 CONFIG REQUIRED)
  endif()
  file(GLOB MESHCOLORS_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cpp)
  pybind11_add_module(_core ${MESHCOLORS_BINDINGS})
  target_link_libraries(_core PRIVATE meshcolors)
  target_compile_definitions(_core PRIVATE MESHCOLORS_HAVE_OIIO=$<BOOL:${MESHCOLORS_OIIO}>)  # HAS_OPENIMAGEIO
  if(MESHCOLORS_STATIC_RUNTIME)
    # --gc-sections drops the unused parts of the static libstdc++ (arc4random@GLIBC_2.36 among
    # them): the module then needs glibc 2.35 instead of 2.36 when built on Debian 12.
    target_link_options(_core PRIVATE -static-libstdc++ -static-libgcc -Wl,--exclude-libs,ALL -Wl,--gc-sections)
  endif()
  # The one version number (project(VERSION) above) as meshcolors._version.__version__.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/_version.py.in
       "# Written by CMake from project(VERSION) in CMakeLists.txt; do not edit.\n__version__ = \"@PROJECT_VERSION@\"\n")
  if(SKBUILD)
    # pip install . / pip wheel .: the package's Python files and _core go into the wheel; the
    # source tree is left alone.
    configure_file(${CMAKE_CURRENT_BINARY_DIR}/_version.py.in ${CMAKE_CURRENT_BINARY_DIR}/_version.py @ONLY)
    install(TARGETS _core LIBRARY DESTINATION meshcolors)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python/meshcolors/ DESTINATION meshcolors
            FILES_MATCHING PATTERN "*.py" PATTERN "*.pyi" PATTERN "py.typed" PATTERN "__pycache__" EXCLUDE)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_version.py DESTINATION meshcolors)
  else()
    # Built straight into the package so `PYTHONPATH=python` works from the source tree. Another
    # folder (e.g. a second build with MESHCOLORS_OIIO=OFF) gets a copy of the package's files.
    set(MESHCOLORS_PYTHON_OUTPUT_DIR ${CMAKE_CURRENT_SOURCE_DIR}/python/meshcolors CACHE PATH
        "Where _core and _version.py are written (a meshcolors package folder)")
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${MESHCOLORS_PYTHON_OUTPUT_DIR})
    configure_file(${CMAKE_CURRENT_BINARY_DIR}/_version.py.in ${MESHCOLORS_PYTHON_OUTPUT_DIR}/_version.py @ONLY)
    if(NOT MESHCOLORS_PYTHON_OUTPUT_DIR STREQUAL "${CMAKE_CURRENT_SOURCE_DIR}/python/meshcolors")
      file(GLOB MESHCOLORS_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/meshcolors/*.py
           ${CMAKE_CURRENT_SOURCE_DIR}/python/meshcolors/*.pyi)
      foreach(f ${MESHCOLORS_PY_FILES})
        get_filename_component(n ${f} NAME)
        configure_file(${f} ${MESHCOLORS_PYTHON_OUTPUT_DIR}/${n} COPYONLY)
      endforeach()
    endif()
  endif()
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
  target_include_directories(fuzz_image PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp)  # test_helpers.h
  target_link_options(fuzz_image PRIVATE -fsanitize=fuzzer)
endif()
