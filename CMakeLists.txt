cmake_minimum_required(VERSION 3.16)
project(ntk_sac LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
option(NTK_SAC_NATIVE "Optimise for this machine's instruction set (-march=native)" ON)
add_compile_options(-Wall -Wextra -Werror)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports false "may be used uninitialized" inside its own AVX-512 intrinsics
  # (avx512fintrin.h, inlined through Eigen) at -O3: not our code, and not fixable there.
  add_compile_options(-Wno-maybe-uninitialized)
endif()
if(NTK_SAC_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(catkin REQUIRED COMPONENTS
  roscpp rosbag std_msgs std_srvs sensor_msgs geometry_msgs rosgraph_msgs tf2_ros tf2_msgs
  message_generation)
find_package(Eigen3 REQUIRED)
find_package(mujoco REQUIRED)
find_package(OpenMP REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_library(EGL_LIBRARY EGL REQUIRED)

add_message_files(FILES Transition.msg)
generate_messages(DEPENDENCIES std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ntk_sac_nn ntk_sac_tasks ntk_sac_sac ntk_sac_pretrain
  CATKIN_DEPENDS message_runtime roscpp rosbag std_msgs std_srvs sensor_msgs geometry_msgs
                 rosgraph_msgs tf2_ros tf2_msgs
  DEPENDS EIGEN3)

# ---------------------------------------------------------------------------------------------
# ROS-free core: one library per subsystem (neural networks, tasks, SAC, pretraining/NTK).
# ---------------------------------------------------------------------------------------------
set(NTK_SAC_MODEL_DIR "${PROJECT_SOURCE_DIR}/models")

# ntk_sac_add_core(<subsystem> <public link dependencies>...): src/<subsystem>/*.cpp as a library.
function(ntk_sac_add_core subsystem)
  file(GLOB sources CONFIGURE_DEPENDS src/${subsystem}/*.cpp)
  if(sources)
    add_library(ntk_sac_${subsystem} ${sources})
    target_include_directories(ntk_sac_${subsystem} PUBLIC include)
    target_include_directories(ntk_sac_${subsystem} SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
    target_link_libraries(ntk_sac_${subsystem} PUBLIC ${ARGN})
  endif()
endfunction()

ntk_sac_add_core(nn OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
ntk_sac_add_core(tasks mujoco::mujoco ${EGL_LIBRARY} PNG::PNG)
ntk_sac_add_core(sac ntk_sac_nn ntk_sac_tasks yaml-cpp)
ntk_sac_add_core(pretrain ntk_sac_nn ntk_sac_sac PNG::PNG)
if(TARGET ntk_sac_tasks)
  target_compile_definitions(ntk_sac_tasks PRIVATE NTK_SAC_MODEL_DIR="${NTK_SAC_MODEL_DIR}"
    NTK_SAC_INSTALL_MODEL_DIR="${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/models")
endif()
set(core_libraries)
foreach(subsystem nn tasks sac pretrain)
  if(TARGET ntk_sac_${subsystem})
    list(APPEND core_libraries ntk_sac_${subsystem})
  endif()
endforeach()

# ---------------------------------------------------------------------------------------------
# Experience as rosbag files of ntk_sac/Transition (rosbag's C++ API needs no master).
# ---------------------------------------------------------------------------------------------
file(GLOB BAG_SOURCES CONFIGURE_DEPENDS src/bag/*.cpp)
if(BAG_SOURCES)
  add_library(ntk_sac_bag ${BAG_SOURCES})
  target_include_directories(ntk_sac_bag PUBLIC include ${catkin_INCLUDE_DIRS})
  target_link_libraries(ntk_sac_bag PUBLIC ${core_libraries} ${catkin_LIBRARIES})
  add_dependencies(ntk_sac_bag ${PROJECT_NAME}_generate_messages_cpp)
endif()

# ---------------------------------------------------------------------------------------------
# The `ntk_sac` command-line tool: the same core, in batch, without a ROS master.
# ---------------------------------------------------------------------------------------------
file(GLOB CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(ntk_sac_cli ${CLI_SOURCES})
set_target_properties(ntk_sac_cli PROPERTIES OUTPUT_NAME ntk_sac)
target_link_libraries(ntk_sac_cli ${core_libraries} CLI11::CLI11)
if(TARGET ntk_sac_bag)
  target_link_libraries(ntk_sac_cli ntk_sac_bag)
  target_compile_definitions(ntk_sac_cli PRIVATE NTK_SAC_HAVE_BAG=1)
endif()

# ---------------------------------------------------------------------------------------------
# Tests: one gtest binary per subsystem (no master), rostests for graph behaviour.
# ---------------------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  foreach(subsystem nn tasks sac pretrain bag)
    file(GLOB test_sources CONFIGURE_DEPENDS test/${subsystem}/*.cpp)
    if(test_sources AND TARGET ntk_sac_${subsystem})
      catkin_add_gtest(test_${subsystem} ${test_sources} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
      target_include_directories(test_${subsystem} PRIVATE test)
      target_link_libraries(test_${subsystem} ntk_sac_${subsystem} ${GTEST_MAIN_LIBRARIES})
    endif()
  endforeach()
endif()

# ---------------------------------------------------------------------------------------------
# Benchmarks (Google Benchmark): built with `make benchmarks`, never run by the tests.
# ---------------------------------------------------------------------------------------------
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_custom_target(benchmarks)
  file(GLOB bench_sources CONFIGURE_DEPENDS bench/*.cpp)
  foreach(source ${bench_sources})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} EXCLUDE_FROM_ALL ${source})
    target_link_libraries(${name} ${core_libraries} benchmark::benchmark)
    add_dependencies(benchmarks ${name})
  endforeach()
endif()

# ---------------------------------------------------------------------------------------------
# Install
# ---------------------------------------------------------------------------------------------
install(TARGETS ${core_libraries}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS ntk_sac_cli RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY models config launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
