cmake_minimum_required(VERSION 3.16)
project(dmpkit_ros2_example LANGUAGES CXX)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(ament_cmake REQUIRED)
find_package(rclcpp REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# The dmpkit headers: an installed copy (find_package(dmpkit)) or this repository's cpp/include.
find_package(dmpkit CONFIG QUIET)
set(DMPKIT_INCLUDE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../include"
    CACHE PATH "Folder holding dmpkit/dmpkit.hpp when dmpkit is not installed")

add_executable(dmpkit_runner src/dmpkit_runner_node.cpp)
if(dmpkit_FOUND)
  target_link_libraries(dmpkit_runner dmpkit::dmpkit)
else()
  target_include_directories(dmpkit_runner PRIVATE "${DMPKIT_INCLUDE_DIR}")
endif()
ament_target_dependencies(dmpkit_runner rclcpp sensor_msgs std_msgs geometry_msgs)

install(TARGETS dmpkit_runner DESTINATION lib/${PROJECT_NAME})

ament_package()
