cmake_minimum_required(VERSION 3.20)
# The version has one source, python/rsolc/_version.py (pyproject.toml reads it too).
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/python/rsolc/_version.py" _rsolc_version_line
     REGEX "^__version__ = ")
string(REGEX REPLACE "^__version__ = \"([^\"]+)\"$" "\\1" RSOLC_VERSION "${_rsolc_version_line}")
project(rsolc VERSION ${RSOLC_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RSOLC_BUILD_PYTHON "Build the rsolc._core Python module" ${SKBUILD})
option(BUILD_TESTING "Build the ctest C++ tests" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
# Debian ships two configs: NLopt::nlopt (C) and NLopt::nlopt_cxx (with the
# C++ algorithms); either carries LN_PRAXIS and the nlopt.hpp wrapper.
if(TARGET NLopt::nlopt_cxx)
  set(RSOLC_NLOPT NLopt::nlopt_cxx)
else()
  set(RSOLC_NLOPT NLopt::nlopt)
endif()
find_package(assimp 5.2 REQUIRED)
# Ray casting for self-shadowing (libembree-dev).
find_package(embree 3.12 REQUIRED)
find_package(Threads REQUIRED)

# The engine: a static PIC library linked into both _core and the tests.
add_library(rsolc_engine STATIC
  cpp/src/attitude.cpp
  cpp/src/brdf.cpp
  cpp/src/lightcurve.cpp
  cpp/src/mesh.cpp
  cpp/src/nn.cpp
  cpp/src/noise.cpp
  cpp/src/optimize.cpp
  cpp/src/parallel.cpp
  cpp/src/radiometry.cpp
  cpp/src/visibility.cpp)
target_include_directories(rsolc_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(rsolc_engine PUBLIC Eigen3::Eigen PRIVATE ${RSOLC_NLOPT} assimp::assimp
                      embree Threads::Threads)
target_compile_options(rsolc_engine PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -fno-math-errno -fno-trapping-math -ffp-contract=off -fopenmp-simd>)

if(RSOLC_BUILD_PYTHON)
  find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core
    python/bindings/module.cpp
    python/bindings/bind_attitude.cpp
    python/bindings/bind_brdf.cpp
    python/bindings/bind_lightcurve.cpp
    python/bindings/bind_mesh.cpp
    python/bindings/bind_nn.cpp
    python/bindings/bind_noise.cpp
    python/bindings/bind_optimize.cpp
    python/bindings/bind_radiometry.cpp
    python/bindings/bind_visibility.cpp)
  target_link_libraries(_core PRIVATE rsolc_engine)
  target_compile_definitions(_core PRIVATE RSOLC_VERSION="${PROJECT_VERSION}")
  install(TARGETS _core DESTINATION rsolc)
  # The shipped data travel inside the package (rsolc.paths.data_path).
  install(DIRECTORY data/ DESTINATION rsolc/data)
  install(DIRECTORY models/ DESTINATION rsolc/models)
endif()

if(BUILD_TESTING)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
  add_executable(rsolc_tests
    tests/cpp/test_attitude.cpp
    tests/cpp/test_brdf.cpp
    tests/cpp/test_lightcurve.cpp
    tests/cpp/test_mesh.cpp
    tests/cpp/test_nn.cpp
    tests/cpp/test_noise.cpp
    tests/cpp/test_optimize.cpp
    tests/cpp/test_radiometry.cpp
    tests/cpp/test_visibility.cpp)
  target_link_libraries(rsolc_tests PRIVATE rsolc_engine GTest::gtest_main)
  target_compile_definitions(rsolc_tests PRIVATE
    RSOLC_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
  gtest_discover_tests(rsolc_tests)
endif()
