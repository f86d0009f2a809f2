cmake_minimum_required(VERSION 3.16)
project(dmpkit_cpp VERSION 0.1.0 LANGUAGES CXX)

# The header-only library: cpp/include/dmpkit/*.hpp, standard library only.
add_library(dmpkit INTERFACE)
target_include_directories(dmpkit INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(dmpkit INTERFACE cxx_std_17)
add_library(dmpkit::dmpkit ALIAS dmpkit)

option(DMPKIT_BUILD_TESTS "Build the stepper the Python tests compare with" ON)
if(DMPKIT_BUILD_TESTS)
  add_executable(dmpkit_stepper tests/stepper.cpp)
  target_link_libraries(dmpkit_stepper PRIVATE dmpkit)
  set_target_properties(dmpkit_stepper PROPERTIES CXX_EXTENSIONS OFF)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    # No -ffast-math: the comparison with the Python runner is to rounding error.
    target_compile_options(dmpkit_stepper PRIVATE -Wall -Wextra -Wpedantic -Werror -O2)
  endif()
endif()

option(DMPKIT_BUILD_BENCHMARKS "Build the step-time benchmark (benchmarks/cpp_runner.py)" OFF)
if(DMPKIT_BUILD_BENCHMARKS)
  add_executable(dmpkit_step_time benchmarks/step_time.cpp)
  target_link_libraries(dmpkit_step_time PRIVATE dmpkit)
  target_compile_options(dmpkit_step_time PRIVATE -O2)
endif()

install(DIRECTORY include/dmpkit DESTINATION include)
install(TARGETS dmpkit EXPORT dmpkitTargets)
install(EXPORT dmpkitTargets NAMESPACE dmpkit:: DESTINATION lib/cmake/dmpkit)
