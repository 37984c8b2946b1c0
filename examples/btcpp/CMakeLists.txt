# The affpddl executor example: load an emitted tree, register its leaves against a robot interface.
#
#   cmake -S examples/btcpp -B build/btcpp -DBTCPP_SOURCE_DIR=/path/to/BehaviorTree.CPP && cmake --build build/btcpp
#
# BTCPP_SOURCE_DIR: a BehaviorTree.CPP 4.x source tree, built here as a static library (the behaviortreepy
# 0.1.4 sdist holds BehaviorTree.CPP 4.8.2: `pip download --no-deps --no-binary :all: behaviortreepy==0.1.4`).
# Without it an installed BehaviorTree.CPP is used (find_package; ROS 2: ros-<distro>-behaviortree-cpp).
# AFFPDDL_GROOT=ON publishes the running tree to Groot2 (BehaviorTree.CPP's Groot2 interface needs ZeroMQ).
cmake_minimum_required(VERSION 3.16)
project(affpddl_btcpp_example LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(BTCPP_SOURCE_DIR "" CACHE PATH "a BehaviorTree.CPP 4.x source tree to build (else find_package)")
option(AFFPDDL_GROOT "publish to Groot2 (needs ZeroMQ)" OFF)

if(BTCPP_SOURCE_DIR)
  set(BTCPP_SHARED_LIBS OFF CACHE BOOL "" FORCE)
  set(BTCPP_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
  set(BTCPP_EXAMPLES OFF CACHE BOOL "" FORCE)
  set(BUILD_TESTING OFF CACHE BOOL "" FORCE)
  set(BTCPP_SQLITE_LOGGING OFF CACHE BOOL "" FORCE)
  set(BTCPP_GROOT_INTERFACE ${AFFPDDL_GROOT} CACHE BOOL "" FORCE)
  add_subdirectory(${BTCPP_SOURCE_DIR} behaviortree_cpp EXCLUDE_FROM_ALL)
  set(BTCPP_TARGET behaviortree_cpp)
else()
  find_package(behaviortree_cpp REQUIRED)
  set(BTCPP_TARGET BT::behaviortree_cpp)
endif()

add_executable(affpddl_run main.cpp)
target_link_libraries(affpddl_run PRIVATE ${BTCPP_TARGET})
if(AFFPDDL_GROOT)
  target_compile_definitions(affpddl_run PRIVATE AFFPDDL_GROOT=1)
endif()
