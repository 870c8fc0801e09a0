cmake_minimum_required(VERSION 3.18)
project(catsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CATSIM_BUILD_TESTS "Build the C++ tests (ctest)" OFF)
option(CATSIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (with float-cast-overflow and float-divide-by-zero)" OFF)
if(DEFINED SKBUILD)
  set(_catsim_python_default ON)
else()
  set(_catsim_python_default OFF)
endif()
option(CATSIM_BUILD_PYTHON "Build the catsim._core Python extension" ${_catsim_python_default})

# --- Eigen: the system package (Debian's libeigen3-dev) first, else the
# cmeel-eigen wheel from PyPI (listed in build-system.requires).
find_package(Eigen3 3.3 CONFIG QUIET)
if(NOT Eigen3_FOUND)
  find_package(Python COMPONENTS Interpreter REQUIRED)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
    OUTPUT_VARIABLE _cmeel_prefix OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
    RESULT_VARIABLE _cmeel_rc)
  if(_cmeel_rc EQUAL 0 AND _cmeel_prefix)
    list(APPEND CMAKE_PREFIX_PATH "${_cmeel_prefix}")
  endif()
  find_package(Eigen3 3.3 CONFIG REQUIRED)
endif()
message(STATUS "catsim: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")

if(CATSIM_SANITIZE)
  # -O1 as the sanitizer documentation recommends: unoptimised code would make
  # the dense-centerline tests take minutes instead of seconds.
  # float-cast-overflow and float-divide-by-zero are not part of "undefined":
  # named here so that a float converted out of range, or a division by zero,
  # fails the tests too.
  set(_catsim_sanitizers address,undefined,float-cast-overflow,float-divide-by-zero)
  add_compile_options(-O1 -fsanitize=${_catsim_sanitizers} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_catsim_sanitizers})
endif()

# --- The numeric core: its own library, linked by the extension and the tests.
add_library(catsim_core STATIC
  cpp/src/arc_chain.cpp
  cpp/src/centerline.cpp
  cpp/src/centerline_clearance.cpp
  cpp/src/step_evaluator.cpp
  cpp/src/centerline3.cpp
  cpp/src/step_evaluator3.cpp
  cpp/src/step_jacobian.cpp
  cpp/src/nlopt_slsqp.cpp)
target_include_directories(catsim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(catsim_core PUBLIC Eigen3::Eigen)
find_package(Threads REQUIRED)
target_link_libraries(catsim_core PUBLIC Threads::Threads)
# dlopen/dlsym: NLopt's C API is loaded at run time (catsim/nlopt_slsqp.hpp says why).
target_link_libraries(catsim_core PUBLIC ${CMAKE_DL_LIBS})
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(catsim_core PRIVATE -Wall -Wextra -Wpedantic)
endif()

if(CATSIM_BUILD_PYTHON)
  find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE
    cpp/bindings/module.cpp
    cpp/bindings/bind_arc_chain.cpp
    cpp/bindings/bind_centerline.cpp
    cpp/bindings/bind_step_evaluator.cpp
    cpp/bindings/bind_step_jacobian.cpp
    cpp/bindings/bind_nlopt_slsqp.cpp)
  target_link_libraries(_core PRIVATE catsim_core)
  install(TARGETS _core DESTINATION catsim)
  # Built-in scenario files ship inside the package.
  install(DIRECTORY scenarios/ DESTINATION catsim/scenarios FILES_MATCHING PATTERN "*.toml")
endif()

if(CATSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp/tests)
endif()
