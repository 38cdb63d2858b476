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
option(NTK_SAC_SANITIZE
  "AddressSanitizer and UndefinedBehaviorSanitizer on everything (scripts/build.sh --sanitize)" OFF)
if(NTK_SAC_SANITIZE)
  # Any UB report fails the program. Instrumented, GCC 12 also reports false "is used
  # uninitialized" inside its AVX-512 intrinsics (through Eigen): not our code, not an error.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -Wno-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(catkin REQUIRED COMPONENTS
  geometry_msgs message_generation rosbag rosgraph_msgs roscpp sensor_msgs std_msgs std_srvs
  tf2_msgs tf2_ros)
find_package(Eigen3 REQUIRED)
find_package(mujoco REQUIRED)
find_package(OpenMP REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
# oneDNN (libdnnl-dev): its CMake config demands OpenCL's development files, so found directly.
find_library(DNNL_LIBRARY dnnl REQUIRED)
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp REQUIRED)
find_library(EGL_LIBRARY EGL REQUIRED)

add_message_files(FILES
  Action.msg EpisodeStats.msg Frame.msg NtkMetrics.msg NtkStats.msg Observation.msg PretrainProgress.msg TaskInfo.msg
  TrainStats.msg Transition.msg)
add_service_files(FILES
  GetTaskInfo.srv LoadCritic.srv PretrainCritic.srv Reset.srv SaveCheckpoint.srv)
generate_messages(DEPENDENCIES sensor_msgs std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ntk_sac_support ntk_sac_nn ntk_sac_tasks ntk_sac_ntk ntk_sac_sac ntk_sac_pretrain ntk_sac_study ntk_sac_bag ntk_sac_ros
  CATKIN_DEPENDS geometry_msgs message_runtime rosbag rosgraph_msgs roscpp sensor_msgs std_msgs
                 std_srvs tf2_msgs tf2_ros
  DEPENDS EIGEN3)

# ---------------------------------------------------------------------------------------------
# The ROS-free core: one library per subsystem. Each depends only on those before it.
# ---------------------------------------------------------------------------------------------
set(share_dir "${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}")

# The package's own headers are on every target's path; ROS's only on those of the bag library,
# the ROS nodes and what uses them (ntk_sac_ros_target), never on the core's. On Debian, ROS's headers are in
# /usr/include, the compiler's own search path, so a narrower path alone would not keep them out:
# the core also searches, first, a directory that shadows every header of the ROS packages we use
# with an #error (made here, at configure time).
set(ros_guard_dir "${CMAKE_CURRENT_BINARY_DIR}/ros_header_guard")
file(REMOVE_RECURSE "${ros_guard_dir}")
find_path(ros_headers_root ros/ros.h HINTS ${catkin_INCLUDE_DIRS})
foreach(ros_package ros rosbag roscpp rosconsole xmlrpcpp std_msgs std_srvs sensor_msgs
        geometry_msgs rosgraph_msgs tf2 tf2_msgs tf2_ros)
  file(GLOB_RECURSE ros_headers RELATIVE "${ros_headers_root}"
    "${ros_headers_root}/${ros_package}/*.h" "${ros_headers_root}/${ros_package}/*.hpp")
  foreach(header ${ros_headers})
    file(WRITE "${ros_guard_dir}/${header}"
      "#error \"${header} is a ROS header: the core libraries (nn, tasks, sac, pretrain) are ROS-free\"\n")
  endforeach()
endforeach()

include_directories(include)
# ROS's include path is per target on purpose (the core must not see it), not global:
#catkin_lint: ignore unused_catkin_include_dirs
# A core target: ROS-free, checked by the compiler (see ros_guard_dir above).
function(ntk_sac_core_target target)
  target_include_directories(${target} BEFORE PRIVATE "${ros_guard_dir}")
  target_include_directories(${target} SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
endfunction()
# A target that uses ROS's headers.
function(ntk_sac_ros_target target)
  target_include_directories(${target} SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
endfunction()

# Support: atomic output files, checked input files and durations, used by every subsystem.
add_library(ntk_sac_support src/support/atomic_file.cpp src/support/duration.cpp
  src/support/files.cpp)
ntk_sac_core_target(ntk_sac_support)

# Neural networks: layers over one parameter buffer, optimisers, checkpoints.
file(GLOB nn_sources CONFIGURE_DEPENDS src/nn/*.cpp)
add_library(ntk_sac_nn ${nn_sources})
ntk_sac_core_target(ntk_sac_nn)
target_link_libraries(ntk_sac_nn PUBLIC ntk_sac_support OpenMP::OpenMP_CXX
  nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
target_include_directories(ntk_sac_nn SYSTEM PRIVATE ${DNNL_INCLUDE_DIR})
target_link_libraries(ntk_sac_nn PRIVATE ${DNNL_LIBRARY})

# Tasks: DeepMind Control tasks in MuJoCo 2.2, headless rendering.
file(GLOB tasks_sources CONFIGURE_DEPENDS src/tasks/*.cpp)
add_library(ntk_sac_tasks ${tasks_sources})
ntk_sac_core_target(ntk_sac_tasks)
target_link_libraries(ntk_sac_tasks PUBLIC ntk_sac_support mujoco::mujoco ${EGL_LIBRARY} PNG::PNG)
target_compile_definitions(ntk_sac_tasks PRIVATE
  NTK_SAC_MODEL_DIR="${PROJECT_SOURCE_DIR}/models"
  NTK_SAC_INSTALL_MODEL_DIR="${share_dir}/models")

# The NTK toolkit (pretrain/ntk.h, pixel_ntk.h): kernels, metrics, heatmaps. Its own library,
# below SAC, because the training loop monitors the critic's NTK as pretraining measures it.
set(ntk_sources src/pretrain/ntk.cpp src/pretrain/pixel_ntk.cpp)
add_library(ntk_sac_ntk ${ntk_sources})
ntk_sac_core_target(ntk_sac_ntk)
target_link_libraries(ntk_sac_ntk PUBLIC ntk_sac_nn ntk_sac_tasks)

# SAC: agent, replay buffer, the training loop and its settings.
file(GLOB sac_sources CONFIGURE_DEPENDS src/sac/*.cpp)
add_library(ntk_sac_sac ${sac_sources})
ntk_sac_core_target(ntk_sac_sac)
target_link_libraries(ntk_sac_sac PUBLIC ntk_sac_ntk yaml-cpp)
target_compile_definitions(ntk_sac_sac PRIVATE
  NTK_SAC_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  NTK_SAC_INSTALL_CONFIG_DIR="${share_dir}/config")

# Pretraining (Algorithm 1).
file(GLOB pretrain_sources CONFIGURE_DEPENDS src/pretrain/*.cpp)
foreach(source ${ntk_sources})
  list(REMOVE_ITEM pretrain_sources ${PROJECT_SOURCE_DIR}/${source})
endforeach()
add_library(ntk_sac_pretrain ${pretrain_sources})
ntk_sac_core_target(ntk_sac_pretrain)
target_link_libraries(ntk_sac_pretrain PUBLIC ntk_sac_sac)

# Studies: study files expanded into runs over seeds, and the statistics of their curves.
file(GLOB study_sources CONFIGURE_DEPENDS src/study/*.cpp)
add_library(ntk_sac_study ${study_sources})
ntk_sac_core_target(ntk_sac_study)
target_link_libraries(ntk_sac_study PUBLIC ntk_sac_sac)

# ---------------------------------------------------------------------------------------------
# Experience as rosbags of ntk_sac/Transition (rosbag's C++ API needs no master).
# ---------------------------------------------------------------------------------------------
file(GLOB bag_sources CONFIGURE_DEPENDS src/bag/*.cpp)
add_library(ntk_sac_bag ${bag_sources})
ntk_sac_ros_target(ntk_sac_bag)
target_link_libraries(ntk_sac_bag PUBLIC ntk_sac_pretrain ${catkin_LIBRARIES})
add_dependencies(ntk_sac_bag ${PROJECT_NAME}_generate_messages_cpp)

# Heap-allocation counting for benchmarks, tests and `ntk_sac bench` (interposes malloc; an
# object library so that the interposition is always linked in, never into the core libraries).
add_library(ntk_sac_allocation_counter OBJECT src/support/allocation_counter.cpp)
ntk_sac_core_target(ntk_sac_allocation_counter)

# ---------------------------------------------------------------------------------------------
# The `ntk_sac` command-line tool: the same core, in batch, without a ROS master.
# ---------------------------------------------------------------------------------------------
file(GLOB cli_sources CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(ntk_sac_cli ${cli_sources})
set_target_properties(ntk_sac_cli PROPERTIES OUTPUT_NAME ntk_sac)
ntk_sac_ros_target(ntk_sac_cli)
target_link_libraries(ntk_sac_cli ntk_sac_bag ntk_sac_study ntk_sac_allocation_counter CLI11::CLI11)

# ---------------------------------------------------------------------------------------------
# ROS nodes: wrapper classes in src/ros/ (ntk_sac_ros), five-line mains in src/nodes/.
# ---------------------------------------------------------------------------------------------
file(GLOB ros_sources CONFIGURE_DEPENDS src/ros/*.cpp)
add_library(ntk_sac_ros ${ros_sources})
ntk_sac_ros_target(ntk_sac_ros)
target_link_libraries(ntk_sac_ros PUBLIC ntk_sac_bag)
add_dependencies(ntk_sac_ros ${PROJECT_NAME}_generate_messages_cpp)

set(nodes agent_node experiment_node pretrain_node random_agent sim_node)
foreach(node ${nodes})
  add_executable(ntk_sac_${node} src/nodes/${node}.cpp)
  set_target_properties(ntk_sac_${node} PROPERTIES OUTPUT_NAME ${node})
  ntk_sac_ros_target(ntk_sac_${node})
  target_link_libraries(ntk_sac_${node} ntk_sac_ros)
endforeach()

# ---------------------------------------------------------------------------------------------
# Tests: one gtest binary per subsystem (no master); rostests for graph behaviour; benchmarks.
# ---------------------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  foreach(subsystem support nn tasks sac pretrain study bag)
    file(GLOB test_sources CONFIGURE_DEPENDS test/${subsystem}/*.cpp)
    catkin_add_gtest(test_${subsystem} ${test_sources}
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    target_include_directories(test_${subsystem} PRIVATE test)
    if(subsystem STREQUAL "bag")
      ntk_sac_ros_target(test_${subsystem})
    else()
      ntk_sac_core_target(test_${subsystem})
    endif()
    target_link_libraries(test_${subsystem} ntk_sac_${subsystem} ntk_sac_allocation_counter
      ${GTEST_MAIN_LIBRARIES})
  endforeach()
  foreach(graph_test agent_node agent_vs_cli camera pipeline pixel_agent pretrain_node sim_node)
    add_rostest_gtest(rostest_${graph_test} test/ros/${graph_test}.test test/ros/${graph_test}.cpp)
    target_link_libraries(rostest_${graph_test} ntk_sac_ros ${GTEST_LIBRARIES})
    target_include_directories(rostest_${graph_test} PRIVATE test)
    ntk_sac_ros_target(rostest_${graph_test})
    foreach(node ${nodes})
      add_dependencies(rostest_${graph_test} ntk_sac_${node})
    endforeach()
  endforeach()
  # The pipeline again with Tanh critics: one more .test of the same test program.
  add_rostest(test/ros/pipeline_tanh.test DEPENDENCIES rostest_pipeline)
  # pretrain.launch replays a bag of 10000 transitions (10 random episodes, written here by
  # `ntk_sac collect`) into pretrain_node.
  set(replay_bag "${CMAKE_CURRENT_BINARY_DIR}/replay_10000.bag")
  add_custom_command(OUTPUT "${replay_bag}"
    COMMAND ntk_sac_cli collect --task cartpole_swingup --episodes 10 --seed 1 --out "${replay_bag}"
    DEPENDS ntk_sac_cli COMMENT "Collecting the replay rostest's bag")
  add_custom_target(rostest_replay_bag DEPENDS "${replay_bag}")
  catkin_add_executable_with_gtest(rostest_replay test/ros/replay.cpp EXCLUDE_FROM_ALL)
  target_link_libraries(rostest_replay ntk_sac_ros ${GTEST_LIBRARIES})
  target_include_directories(rostest_replay PRIVATE test)
  ntk_sac_ros_target(rostest_replay)
  add_dependencies(rostest_replay rostest_replay_bag ntk_sac_pretrain_node)
  add_dependencies(tests rostest_replay)
  add_rostest(test/ros/replay.test ARGS "bag:=${replay_bag}" DEPENDENCIES rostest_replay)
  add_dependencies(tests ntk_sac_cli)
  # The settings table's copies in docs/ and config/ against the table itself.
  add_test(NAME settings_docs COMMAND ${PROJECT_SOURCE_DIR}/test/cli/settings_docs.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  # The built command-line tool as a user drives it: exit statuses, --json, presets, SIGINT.
  add_test(NAME cli COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_cli.sh
    $<TARGET_FILE:ntk_sac_cli>)
  set_tests_properties(cli PROPERTIES TIMEOUT 300)
  # SIGINT while train or collect starts up: the handler comes first (strace), clean stops.
  add_test(NAME early_sigint COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/cli/early_sigint.py
    $<TARGET_FILE:ntk_sac_cli> ${CMAKE_CURRENT_BINARY_DIR})
  # A full disk (a small tmpfs; root only, skipped otherwise): clean failures, previous files kept.
  add_test(NAME full_disk COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_full_disk.sh
    $<TARGET_FILE:ntk_sac_cli>)
  set_tests_properties(full_disk PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # A small study end to end: run, SIGINT and resume, plan | parallel, report.
  add_test(NAME study COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_study.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(study PROPERTIES TIMEOUT 300)
  # A two-run study of Fourier-feature critics (FFN), one of them pretrained.
  add_test(NAME fourier_study COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_fourier_study.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(fourier_study PROPERTIES TIMEOUT 300)
  # A two-run pixel (SAC+AE) study, one of them pretrained from frames.
  add_test(NAME pixel_study COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_pixel_study.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(pixel_study PROPERTIES TIMEOUT 300)
  # The same as a Slurm job array on a one-node cluster of this machine (munge, slurm-wlm).
  add_test(NAME slurm COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_slurm.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(slurm PROPERTIES TIMEOUT 300)
  # A whole-agent checkpoint into pytorch_sac's SACAgent through scripts/load_pytorch_sac.py
  # (the PyTorch part is skipped without python3-torch).
  add_test(NAME load_pytorch_sac COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_load_pytorch_sac.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(load_pytorch_sac PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # A pretrained critic into pytorch_sac's DoubleQCritic, its NTK against torch.autograd's
  # (scripts/check_pytorch.py; skipped without python3-torch).
  add_test(NAME check_pytorch COMMAND bash ${PROJECT_SOURCE_DIR}/test/cli/test_check_pytorch.sh
    $<TARGET_FILE:ntk_sac_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(check_pytorch PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # A pixel agent's checkpoint into pytorch_sac_ae's modules, outputs compared on the same frames.
  add_test(NAME load_pytorch_sac_ae COMMAND bash
    ${PROJECT_SOURCE_DIR}/test/cli/test_load_pytorch_sac_ae.sh $<TARGET_FILE:ntk_sac_cli>
    ${PROJECT_SOURCE_DIR})
  set_tests_properties(load_pytorch_sac_ae PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # Every parameter experiment_node, pretrain_node and random_agent read is documented.
  add_test(NAME config_documented COMMAND /usr/bin/python3
    ${PROJECT_SOURCE_DIR}/test/config/check_documented.py ${PROJECT_SOURCE_DIR})
  # Every <arg> a launch file declares has a doc (what `roslaunch --ros-args` shows).
  add_test(NAME launch_docs COMMAND /usr/bin/python3
    ${PROJECT_SOURCE_DIR}/test/launch/check_arg_docs.py ${PROJECT_SOURCE_DIR})
  # multi_seed.launch, tiny, ends by itself with both runs done and every bag closed.
  add_test(NAME multi_seed_ends COMMAND bash ${PROJECT_SOURCE_DIR}/test/launch/multi_seed_ends.sh
    ${CATKIN_DEVEL_PREFIX})
  set_tests_properties(multi_seed_ends PROPERTIES TIMEOUT 200)
  # pytorch_reference.launch and pytorch_reference_pixels.launch end by themselves when their
  # budget ends inside an episode (need PyTorch; skipped without it).
  add_test(NAME pytorch_reference_ends COMMAND bash
    ${PROJECT_SOURCE_DIR}/test/launch/pytorch_reference_ends.sh ${CATKIN_DEVEL_PREFIX})
  set_tests_properties(pytorch_reference_ends PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  add_test(NAME pytorch_reference_pixels_ends COMMAND bash
    ${PROJECT_SOURCE_DIR}/test/launch/pytorch_reference_ends.sh ${CATKIN_DEVEL_PREFIX} pixels)
  set_tests_properties(pytorch_reference_pixels_ends PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # The libFuzzer targets of test/fuzz/ (clang, ASAN+UBSAN): built against the libraries above,
  # every saved crash input replayed, then each target fuzzed for 20 s. Release builds only: the
  # targets bring clang's sanitizer runtime, which cannot share a program with GCC's of a
  # sanitizer build's libraries.
  if(NOT NTK_SAC_SANITIZE)
    get_filename_component(workspace_dir ${CATKIN_DEVEL_PREFIX} DIRECTORY)
    add_test(NAME fuzz COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh 20)
    set_tests_properties(fuzz PROPERTIES TIMEOUT 600 ENVIRONMENT "NTK_SAC_WS=${workspace_dir}")
  endif()
  # Benchmarks (Google Benchmark): built by `make benchmarks`, run by hand, never by ctest.
  find_package(benchmark REQUIRED)
  add_custom_target(benchmarks)
  set(benchmarks bench_pretrain bench_sac bench_tasks)
  foreach(bench ${benchmarks})
    add_executable(${bench} EXCLUDE_FROM_ALL bench/${bench}.cpp)
    target_link_libraries(${bench} ntk_sac_bag ntk_sac_allocation_counter benchmark::benchmark)
    ntk_sac_ros_target(${bench})
    add_dependencies(benchmarks ${bench})
  endforeach()
  # Installed only if built (`make benchmarks`).
  install(TARGETS ${benchmarks} OPTIONAL RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

# ---------------------------------------------------------------------------------------------
# Install
# ---------------------------------------------------------------------------------------------
install(TARGETS ntk_sac_support ntk_sac_nn ntk_sac_tasks ntk_sac_ntk ntk_sac_sac ntk_sac_pretrain ntk_sac_study ntk_sac_bag ntk_sac_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION})
install(TARGETS ntk_sac_cli
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
foreach(node ${nodes})
  install(TARGETS ntk_sac_${node} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endforeach()
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY models config launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
catkin_install_python(PROGRAMS bench/pytorch_encoder.py bench/pytorch_pixels.py
  bench/pytorch_sac_update.py scripts/check_pytorch.py scripts/load_pytorch_sac.py
  scripts/load_pytorch_sac_ae.py scripts/plot_study.py
  scripts/pytorch_sac_agent.py scripts/pytorch_sac_ae_agent.py
  scripts/wait_for_agents.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES scripts/ntk_sac_torch.py scripts/pytorch_sac_ae.py scripts/safetensors_raw.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})  # their module
install(PROGRAMS bench/compare_pytorch.sh bench/compare_pytorch_fourier.sh
  bench/compare_pytorch_pixels.sh scripts/build.sh
  scripts/experiment.sh scripts/experiment_ros.sh scripts/install_deps.sh scripts/print_curves.sh scripts/setup.sh
  scripts/slurm_study.sh
  scripts/test.sh
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
