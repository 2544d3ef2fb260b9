cmake_minimum_required(VERSION 3.25)
project(tbt VERSION 0.1.0 LANGUAGES C CXX)

# One build for every process, library and test of TbT. Layout: see README.md.
set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(CTest)

find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Bullet REQUIRED)
find_package(urdfdom REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
find_package(benchmark QUIET)

# Warnings for our own code only (generated code is built without them).
add_library(tbt_warnings INTERFACE)
target_compile_options(tbt_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
add_library(tbt::warnings ALIAS tbt_warnings)

# Where the shipped data lives, for defaults baked into the binaries (overridable at run time).
set(TBT_SOURCE_ROOT "${CMAKE_CURRENT_SOURCE_DIR}")
set(TBT_DEFAULT_ROBOT "${CMAKE_CURRENT_SOURCE_DIR}/common/robot/models/m3neony")
set(TBT_DEFAULT_DDS_PROFILES "${CMAKE_CURRENT_SOURCE_DIR}/deploy/dds/profiles.xml")

# Process-level tests each get a DDS domain id of their own, so `ctest -j` never mixes samples.
# A second build tree whose tests run at the same time as this one's needs ids (and the HTTP
# ports derived from them) of its own: configure it with e.g. -DTBT_FIRST_DOMAIN_ID=120.
set(TBT_FIRST_DOMAIN_ID 10 CACHE STRING "DDS domain id of the first process-level test")
set_property(GLOBAL PROPERTY TBT_NEXT_DOMAIN_ID ${TBT_FIRST_DOMAIN_ID})
function(tbt_next_domain_id out_var)
  get_property(id GLOBAL PROPERTY TBT_NEXT_DOMAIN_ID)
  math(EXPR next "${id} + 1")
  set_property(GLOBAL PROPERTY TBT_NEXT_DOMAIN_ID ${next})
  set(${out_var} ${id} PARENT_SCOPE)
endfunction()

include(cmake/tbt_fuzz.cmake)

add_subdirectory(idl)
add_subdirectory(common)
# TBT_SKIP_DIRS (e.g. "hw;analysis"): leave folders out of a developer's build while they are rebuilt.
if(NOT "hw" IN_LIST TBT_SKIP_DIRS)
  add_subdirectory(hw)
endif()
add_subdirectory(sim)
add_subdirectory(services)
add_subdirectory(teach)
if(BUILD_TESTING)
  add_subdirectory(tests)  # last: process tests name the executables above
endif()
