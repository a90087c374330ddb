cmake_minimum_required(VERSION 3.16)
project(intensity_loop_closure VERSION 0.1.0 LANGUAGES CXX)

# ILC_CORE_ONLY builds the ROS-free core library, its tests and benchmarks with plain CMake (no
# catkin, no ROS): used for the sanitizer build in CI and for quick work on the algorithms.
option(ILC_CORE_ONLY "Build only the ROS-free core, its tests and benchmarks" OFF)
option(ILC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ILC_BUILD_BENCHMARKS "Build the Google Benchmark programs in benchmark/" ON)
option(ILC_BUILD_FUZZERS "Build the libFuzzer targets in test/fuzz (needs clang)" OFF)
# Off by default: another compiler or library version (e.g. GCC 9 on Noetic) may warn where this
# one does not, and a warning must not stop a user's build. CI turns it on.
option(ILC_WERROR "Treat the project's warnings as errors" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

if(ILC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Warnings on the project's own targets only; dependencies come in as SYSTEM headers.
set(ILC_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion)
if(ILC_WERROR)
  list(APPEND ILC_WARNINGS -Werror)
endif()
function(ilc_target_warnings target)
  target_compile_options(${target} PRIVATE ${ILC_WARNINGS})
endfunction()

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d dnn)
find_package(Eigen3 REQUIRED)
find_package(SQLite3 REQUIRED)
# PCL >= 1.10 (Noetic has 1.10) for the optional GICP refinement (registration, filters). Found by
# hand: PCLConfig.cmake looks for VTK, whose Debian config fails without MPI, and the core needs
# none of it. Another PCL: -DPCL_INCLUDE_DIR=<prefix>/include/pcl-1.x, or PCL_DIR (the folder of its
# PCLConfig.cmake) or PCL_ROOT (its prefix), as variables or in the environment.
set(ILC_PCL_HINTS)
foreach(dir "${PCL_DIR}" "$ENV{PCL_DIR}")
  if(dir)  # <prefix>/share/pcl-1.x or <prefix>/lib[/<arch>]/cmake/pcl
    foreach(up ../.. ../../.. ../../../..)
      get_filename_component(prefix "${dir}/${up}" ABSOLUTE)
      list(APPEND ILC_PCL_HINTS "${prefix}/include")
    endforeach()
  endif()
endforeach()
foreach(prefix "${PCL_ROOT}" "$ENV{PCL_ROOT}")
  if(prefix)
    list(APPEND ILC_PCL_HINTS "${prefix}/include")
  endif()
endforeach()
# Newest first; versions below 1.10 are in the list so that they are rejected by name, not missed.
set(ILC_PCL_SUFFIXES)
foreach(minor RANGE 7 40)
  list(INSERT ILC_PCL_SUFFIXES 0 pcl-1.${minor})
endforeach()
find_path(PCL_INCLUDE_DIR pcl/registration/gicp.h HINTS ${ILC_PCL_HINTS}
  PATH_SUFFIXES ${ILC_PCL_SUFFIXES})
if(NOT PCL_INCLUDE_DIR)
  message(FATAL_ERROR "PCL headers not found: install libpcl-dev (scripts/setup.sh), or pass "
    "-DPCL_INCLUDE_DIR=<prefix>/include/pcl-1.x")
endif()
if(NOT EXISTS "${PCL_INCLUDE_DIR}/pcl/pcl_config.h")
  message(FATAL_ERROR "${PCL_INCLUDE_DIR}/pcl/pcl_config.h not found: cannot tell the PCL version")
endif()
file(STRINGS "${PCL_INCLUDE_DIR}/pcl/pcl_config.h" ILC_PCL_VERSION_LINES
  REGEX "^#define PCL_(MAJOR|MINOR|REVISION)_VERSION ")
set(ILC_PCL_VERSION)
foreach(part MAJOR MINOR REVISION)
  string(REGEX MATCH "PCL_${part}_VERSION ([0-9]+)" match "${ILC_PCL_VERSION_LINES}")
  if(NOT match)
    message(FATAL_ERROR "No PCL_${part}_VERSION in ${PCL_INCLUDE_DIR}/pcl/pcl_config.h")
  endif()
  list(APPEND ILC_PCL_VERSION ${CMAKE_MATCH_1})
endforeach()
string(REPLACE ";" "." ILC_PCL_VERSION "${ILC_PCL_VERSION}")
if(ILC_PCL_VERSION VERSION_LESS 1.10)
  message(FATAL_ERROR "PCL ${ILC_PCL_VERSION} (${PCL_INCLUDE_DIR}) is too old: PCL 1.10 or newer "
    "is needed. Point -DPCL_INCLUDE_DIR (or PCL_DIR) at a newer one.")
endif()
message(STATUS "PCL ${ILC_PCL_VERSION}: ${PCL_INCLUDE_DIR}")
# The libraries of the same installation first: <prefix>/lib beside <prefix>/include/pcl-1.x.
get_filename_component(ILC_PCL_PREFIX "${PCL_INCLUDE_DIR}/../.." ABSOLUTE)
set(ILC_PCL_LIBRARIES)
foreach(component registration filters search kdtree common)
  find_library(PCL_${component}_LIBRARY pcl_${component}
    HINTS "${ILC_PCL_PREFIX}/lib" "${ILC_PCL_PREFIX}/lib64")
  if(NOT PCL_${component}_LIBRARY)
    message(FATAL_ERROR "libpcl_${component} not found: install libpcl-dev (scripts/setup.sh)")
  endif()
  list(APPEND ILC_PCL_LIBRARIES ${PCL_${component}_LIBRARY})
endforeach()
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)

if(NOT ILC_CORE_ONLY)
  find_package(catkin REQUIRED COMPONENTS
    roscpp nodelet pluginlib rosbag sensor_msgs std_msgs geometry_msgs visualization_msgs
    image_transport cv_bridge tf2 tf2_ros tf2_msgs nav_msgs message_generation)
  add_message_files(FILES LoopClosure.msg LoopClosureArray.msg StageTiming.msg)
  add_service_files(FILES SaveDatabase.srv ResetSession.srv GetStatus.srv GetKeyframe.srv)
  generate_messages(DEPENDENCIES std_msgs geometry_msgs)
  # Optional: the nodelet's thresholds at run time (cfg/Thresholds.cfg). Debian:
  # libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure (scripts/setup.sh);
  # without them the thresholds are fixed at start-up.
  set(ILC_DYNAMIC_RECONFIGURE)
  find_package(dynamic_reconfigure QUIET)
  if(dynamic_reconfigure_FOUND)
    execute_process(COMMAND ${PYTHON_EXECUTABLE} -c
                      "import dynamic_reconfigure.parameter_generator_catkin"
                    RESULT_VARIABLE ILC_DYNAMIC_RECONFIGURE_PYTHON OUTPUT_QUIET ERROR_QUIET)
    if(ILC_DYNAMIC_RECONFIGURE_PYTHON EQUAL 0)
      generate_dynamic_reconfigure_options(cfg/Thresholds.cfg)
      set(ILC_DYNAMIC_RECONFIGURE dynamic_reconfigure)
    endif()
  endif()
  if(NOT ILC_DYNAMIC_RECONFIGURE)
    message(STATUS "dynamic_reconfigure (with its Python generator) not found: the nodelet's "
      "thresholds are fixed at start-up")
  endif()
  catkin_package(
    INCLUDE_DIRS include
    LIBRARIES ilc_common ilc_image ilc_features ilc_hbst ilc_bow ilc_store ilc_refine ilc_detector
              ilc_io ilc_sim ilc_eval ilc_backend ilc_ros ilc_rosbag ilc_nodelet
    CATKIN_DEPENDS roscpp nodelet pluginlib sensor_msgs std_msgs geometry_msgs visualization_msgs
                   image_transport cv_bridge tf2_ros tf2_msgs nav_msgs message_runtime
                   ${ILC_DYNAMIC_RECONFIGURE})
  set(ILC_LIB_DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
  set(ILC_BIN_DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
else()
  enable_testing()
  set(ILC_LIB_DESTINATION lib)
  set(ILC_BIN_DESTINATION bin)
endif()

# --------------------------------------------------------------------------------------------
# Libraries by stage, in the order data flows; one folder of src/ and include/ per library, and
# each links only what it uses. Runtime stages (a robot links these): ilc_common -> ilc_image ->
# ilc_features -> ilc_hbst / ilc_bow -> ilc_store, ilc_refine -> ilc_detector, plus ilc_io.
# Beside them, not runtime code: ilc_sim (simulator), ilc_eval (evaluation), ilc_backend
# (reference pose graph). All are ROS-free; doc/architecture.md draws the data path.
# --------------------------------------------------------------------------------------------
function(ilc_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(${name} ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  ilc_target_warnings(${name})
  # sqrt without the errno branch: the core never relies on errno from maths functions.
  target_compile_options(${name} PRIVATE -fno-math-errno)
endfunction()

# Shared by every stage: bounds-checked serialisation and file envelopes, configuration problem
# messages, enumeration names, descriptor distances, order statistics.
ilc_library(ilc_common
  SOURCES src/common/binary_io.cpp src/common/statistics.cpp
  PRIVATE ZLIB::ZLIB)
target_include_directories(ilc_common SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
# Image formation (Sec. III-A, Eq. 1-2): cloud decoding, spherical projection, row filling,
# intensity mapping, panoramas.
ilc_library(ilc_image
  SOURCES
    src/image/point_buffer.cpp
    src/image/cloud_decoder.cpp
    src/image/projection_config.cpp
    src/image/spherical_projection.cpp
    src/image/row_filling.cpp
    src/image/intensity_mapping.cpp
    src/image/panorama.cpp
    src/image/panorama_builder.cpp
    src/image/local_map.cpp
    src/image/bev_image.cpp
    src/image/deskew.cpp
  PUBLIC ilc_common opencv_core opencv_imgproc)
# The local map's pixel loop vectorises only with a sqrt that need not set errno and selects that
# may evaluate both sides (local_map.cpp).
set_source_files_properties(src/image/local_map.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
# Features (Sec. III-B): FAST + ORB / BRISK / SURF, the learned detector and descriptor.
ilc_library(ilc_features
  SOURCES
    src/features/descriptor_format.cpp
    src/features/feature_extractor.cpp
    src/features/circular_padding.cpp
    src/features/keypoint_validity.cpp
    src/features/orb_extractor.cpp
    src/features/circular_orb.cpp
    src/features/brisk_extractor.cpp
    src/features/brisk_descriptor.cpp
    src/features/surf_descriptor.cpp
    src/features/fast_hessian_detector.cpp
    src/features/surf_extractor.cpp
    src/features/keypoint_heatmap.cpp
    src/features/linear_head.cpp
    src/features/learned_extractor.cpp
    src/features/bev_features.cpp
  PUBLIC ilc_image opencv_features2d opencv_dnn)
# Retrieval (Sec. III-C): HBST (Schlegel & Grisetti 2018) and the bag of words (DBoW2-style).
ilc_library(ilc_hbst
  SOURCES src/index/hbst/hbst_index.cpp
  PUBLIC ilc_common opencv_core)
ilc_library(ilc_bow
  SOURCES
    src/index/bow/kmeans.cpp
    src/index/bow/bow_vector.cpp
    src/index/bow/bow_vocabulary.cpp
    src/index/bow/vocabulary_training.cpp
    src/index/bow/orbslam_vocabulary.cpp
    src/index/bow/bow_database.cpp
  PUBLIC ilc_features)
# The keyframe store (SQLite) and the snapshots of the indexes (HBST, BoW) beside it.
ilc_library(ilc_store
  SOURCES src/store/keyframe_store.cpp src/store/database_snapshot.cpp
  PUBLIC ilc_features ilc_hbst ilc_bow
  PRIVATE SQLite::SQLite3)
# Optional GICP refinement of an accepted closure (PCL registration).
ilc_library(ilc_refine
  SOURCES src/refine/icp_refiner.cpp
  PUBLIC ilc_image
  PRIVATE ${ILC_PCL_LIBRARIES})
target_include_directories(ilc_refine SYSTEM PRIVATE ${PCL_INCLUDE_DIR})
# GCC 12 reports a false -Warray-bounds inside Eigen's SSE loads as PCL instantiates them.
set_source_files_properties(src/refine/icp_refiner.cpp PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)
# The detector (Sec. III-D): configuration, descriptor matching, geometric verification, the
# pipeline that queries, verifies and adds each scan.
ilc_library(ilc_detector
  SOURCES
    src/detector/detector_config.cpp
    src/detector/descriptor_matcher.cpp
    src/detector/geometric_verifier.cpp
    src/detector/planar_fit.cpp
    src/detector/loop_detector.cpp
  PUBLIC ilc_image ilc_features ilc_hbst ilc_bow ilc_store ilc_refine)

# Not runtime code. The simulator (issue 8): procedural town, ray caster, LiDAR models (beam
# tables from the sensor presets of config/sensors, read with ilc_io), drives.
ilc_library(ilc_sim
  SOURCES
    src/sim/sim_world.cpp
    src/sim/sim_surface.cpp
    src/sim/town_generator.cpp
    src/sim/ray_caster.cpp
    src/sim/lidar_model.cpp
    src/sim/lidar_simulator.cpp
    src/sim/sim_trajectory.cpp
    src/sim/sim_traffic.cpp
    src/sim/sim_sequence.cpp
    src/sim/sim_odometry.cpp
    src/sim/sim_output.cpp
    src/sim/synthetic_scan.cpp
  PUBLIC ilc_image
  PRIVATE ilc_io)
# The evaluation (Sec. V): ground truth, precision-recall, closure poses, trajectory error.
ilc_library(ilc_eval
  SOURCES
    src/eval/ground_truth.cpp
    src/eval/evaluation.cpp
    src/eval/closure_evaluation.cpp
    src/eval/detector_evaluation.cpp
    src/eval/trajectory_error.cpp
  PUBLIC ilc_detector ilc_sim)
# The reference pose-graph backend (issue 18), Ceres. Ceres stays private (pose_graph.h does not
# include it); as an imported target its include directories are SYSTEM. CERES_LIBRARIES names
# the target in every version: Ceres::ceres from 2.0, plain ceres in 1.x (Noetic has 1.14), whose
# config also sets CERES_INCLUDE_DIRS (2.x leaves it empty).
find_package(Ceres REQUIRED)
ilc_library(ilc_backend
  SOURCES src/backend/pose_graph.cpp src/backend/closure_graph.cpp
  PUBLIC ilc_common
  PRIVATE ${CERES_LIBRARIES})
target_include_directories(ilc_backend SYSTEM PRIVATE ${CERES_INCLUDE_DIRS})

# --------------------------------------------------------------------------------------------
# I/O library: ROS-free readers of files (KITTI .bin, PCD) and YAML configuration.
# --------------------------------------------------------------------------------------------
ilc_library(ilc_io
  SOURCES
    src/io/kitti_reader.cpp
    src/io/pcd_reader.cpp
    src/io/config_yaml.cpp
  PUBLIC ilc_detector yaml-cpp)
target_compile_definitions(ilc_io PRIVATE
  ILC_SOURCE_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config"
  ILC_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_PREFIX}/share/${PROJECT_NAME}/config")
set(ILC_CORE_LIBRARIES ilc_common ilc_image ilc_features ilc_hbst ilc_bow ilc_store ilc_refine
  ilc_detector ilc_sim ilc_eval ilc_backend ilc_io)

set(ILC_SHARED_DATA_DEFAULT "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
set(ILC_SHARED_MODELS_DEFAULT "${CMAKE_CURRENT_SOURCE_DIR}/../shared/models")

# Test support: locating ../shared/data (or $ILC_DATA_DIR), loading real scans, running programs.
add_library(ilc_test_support STATIC test/support/test_data.cpp test/support/command.cpp)
target_include_directories(ilc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/test/support)
target_link_libraries(ilc_test_support PUBLIC ${ILC_CORE_LIBRARIES} opencv_imgcodecs)
target_compile_definitions(ilc_test_support PRIVATE
  ILC_SHARED_DATA_DEFAULT="${ILC_SHARED_DATA_DEFAULT}"
  ILC_SHARED_MODELS_DEFAULT="${ILC_SHARED_MODELS_DEFAULT}"
  ILC_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
ilc_target_warnings(ilc_test_support)

# Core tests: test/core/test_<module>.cpp, no ROS.
set(ILC_CORE_TESTS
  binary_io
  cloud_decoder
  spherical_projection
  row_filling
  intensity_mapping
  panorama_builder
  # motion within a sweep (issue 23)
  deskew
  # local maps of sparse sensors (issue 19)
  local_map
  # keyframe policy and exclusion in seconds and metres (issue 20)
  keyframe_policy
  # closures per place: order, non-maximum suppression, minimum interval (issue 20)
  closure_flow
  io_readers
  real_scans_kitti
  synthetic_scan
  # features (issue 3)
  feature_extractor
  circular_padding
  keypoint_validity
  surf_descriptor
  fast_hessian_detector
  keypoint_heatmap
  learned_extractor
  orb_extractor
  brisk_extractor
  surf_extractor
  # hbst (issue 4)
  hbst_index
  # bag of words (issue 5)
  kmeans
  bow_vocabulary
  bow_database
  # simulator (issue 8)
  ray_caster
  lidar_model
  sim_world
  lidar_simulator
  sim_trajectory
  sim_output
  # loop detector (issue 6)
  geometric_verifier
  keyframe_store
  loop_detector
  database_full
  bev
  # evaluation (issue 9)
  ground_truth
  evaluation
  closure_evaluation
  detector_evaluation
  # pose-graph backend (issue 18)
  trajectory_error
  pose_graph
  closure_graph
)
if(ILC_CORE_ONLY)
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
    add_library(GTest::gtest_main ALIAS gtest_main)
  elseif(NOT TARGET GTest::gtest_main)
    # FindGTest before CMake 3.20 (Ubuntu 20.04 has 3.16) names it GTest::Main.
    add_library(GTest::gtest_main INTERFACE IMPORTED)
    set_target_properties(GTest::gtest_main PROPERTIES INTERFACE_LINK_LIBRARIES GTest::Main)
  endif()
  include(GoogleTest)
endif()

function(ilc_add_core_test name)
  set(target test_${name})
  if(ILC_CORE_ONLY)
    add_executable(${target} test/core/test_${name}.cpp)
    target_link_libraries(${target} ilc_test_support GTest::gtest_main)
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60)
  else()
    catkin_add_gtest(${target} test/core/test_${name}.cpp)
    target_link_libraries(${target} ilc_test_support ${GTEST_MAIN_LIBRARIES})
  endif()
  ilc_target_warnings(${target})
endfunction()

if(ILC_CORE_ONLY OR CATKIN_ENABLE_TESTING)
  foreach(name ${ILC_CORE_TESTS})
    ilc_add_core_test(${name})
  endforeach()
  target_link_libraries(test_pose_graph ilc_backend)
  target_link_libraries(test_closure_graph ilc_backend)
  # The store test inspects the SQLite file directly (SQLite is private to ilc_store).
  target_link_libraries(test_keyframe_store SQLite::SQLite3)
  # The crash tests put a VFS under SQLite to stop it in a checkpoint.
  target_link_libraries(test_loop_detector SQLite::SQLite3)
endif()

# Google Benchmark programs: benchmark/bench_<name>.cpp (they print figures; they are not tests).
set(ILC_BENCHMARKS
  panorama
  # features (issue 3)
  features
  # hbst (issue 4)
  hbst_index
  # bag of words (issue 5)
  bow
  # simulator (issue 8)
  simulator
  # loop detector (issue 6)
  loop_detector
  # pose-graph backend (issue 18)
  pose_graph
)
# Optional: without a usable Google Benchmark the rest still builds (e.g. a catkin workspace where
# rosdep skipped test dependencies). ILC_HAVE_BENCHMARK says whether bench_* are built.
set(ILC_HAVE_BENCHMARK OFF)
if(ILC_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(NOT benchmark_FOUND)
    message(WARNING "Google Benchmark not found: benchmarks skipped; install libbenchmark-dev")
  else()
    # benchmark/ ends with benchmark::Shutdown(), which 1.5 (Ubuntu 20.04) does not have.
    include(CheckCXXSourceCompiles)
    set(CMAKE_REQUIRED_LIBRARIES benchmark::benchmark)
    check_cxx_source_compiles("#include <benchmark/benchmark.h>
      int main() { benchmark::Shutdown(); return benchmark::kSecond; }" ILC_BENCHMARK_USABLE)
    unset(CMAKE_REQUIRED_LIBRARIES)
    if(ILC_BENCHMARK_USABLE)
      set(ILC_HAVE_BENCHMARK ON)
    else()
      message(WARNING "Google Benchmark ${benchmark_VERSION} lacks benchmark::Shutdown() or "
        "kSecond (see CMakeFiles/CMakeError.log): benchmarks skipped; install 1.6 or newer")
    endif()
  endif()
endif()
if(ILC_HAVE_BENCHMARK)
  foreach(name ${ILC_BENCHMARKS})
    add_executable(bench_${name} benchmark/bench_${name}.cpp)
    target_link_libraries(bench_${name} ilc_test_support benchmark::benchmark)
    ilc_target_warnings(bench_${name})
  endforeach()
  target_link_libraries(bench_pose_graph ilc_backend)
endif()
# The detector's hour-long soak (issue 21): a plain program that prints figures.
if(ILC_BUILD_BENCHMARKS)
  add_executable(soak_detector benchmark/soak_detector.cpp)
  target_link_libraries(soak_detector ilc_test_support)
  ilc_target_warnings(soak_detector)
endif()

# --------------------------------------------------------------------------------------------
# Command-line program: `ilc <subcommand>`. Built in both builds: a core-only build reads KITTI,
# PCD and synthetic scans (bag_io_none.cpp says why bags are not there); the catkin build adds
# ROS bags (bag_io_ros.cpp, ilc_rosbag).
# --------------------------------------------------------------------------------------------
add_executable(ilc
  src/tools/ilc_main.cpp
  src/tools/input_loader.cpp
  src/tools/local_map_run.cpp
  src/tools/command_panorama.cpp
  src/tools/feature_options.cpp
  src/tools/keyframe_options.cpp
  src/tools/command_features.cpp
  src/tools/command_train_vocabulary.cpp
  src/tools/command_simulate.cpp
  src/tools/command_match.cpp
  src/tools/command_db.cpp
  src/tools/command_detect.cpp
  src/tools/command_evaluate.cpp
)
# CLI11 is header-only. Ubuntu 20.04 has no package of it (rosdep's cli11 key is null there): pass
# -DCLI11_INCLUDE_DIR=<CLI11 source>/include.
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp)
if(NOT CLI11_INCLUDE_DIR)
  message(FATAL_ERROR "CLI11 (CLI/CLI.hpp) not found: install libcli11-dev (scripts/setup.sh), or "
    "pass -DCLI11_INCLUDE_DIR=<CLI11 source>/include (doc/install.md)")
endif()
target_include_directories(ilc PRIVATE src/tools)
target_include_directories(ilc SYSTEM PRIVATE ${CLI11_INCLUDE_DIR})
target_link_libraries(ilc ilc_io ilc_eval ilc_backend opencv_imgcodecs nlohmann_json::nlohmann_json)
ilc_target_warnings(ilc)
if(ILC_CORE_ONLY)
  target_sources(ilc PRIVATE src/tools/bag_io_none.cpp)
  # The core-only program on real KITTI scans, and its clear error for a bag.
  add_executable(test_ilc_core_cli test/core/test_ilc_core_cli.cpp)
  target_link_libraries(test_ilc_core_cli ilc_test_support nlohmann_json::nlohmann_json
    GTest::gtest_main)
  target_compile_definitions(test_ilc_core_cli PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_ilc_core_cli ilc)
  ilc_target_warnings(test_ilc_core_cli)
  gtest_discover_tests(test_ilc_core_cli DISCOVERY_TIMEOUT 60)
  # Nothing of ROS reaches the core-only build: no ROS header in any object's dependencies, no
  # ROS library linked into ilc.
  add_test(NAME core_only_has_no_ros
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/check_no_ros.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:ilc>)
endif()

if(ILC_CORE_ONLY)
  return()
endif()

# --------------------------------------------------------------------------------------------
# ROS glue: PointCloud2 conversion, parameters, messages, the nodelet; bags for the tools.
# --------------------------------------------------------------------------------------------
add_library(ilc_ros
  src/ros/pointcloud2_conversion.cpp
  # nodelet (issue 7): parameters, queue, timings, drawing, messages
  src/ros/parameter_conversion.cpp
  src/ros/nodelet_options.cpp
  src/ros/timing_window.cpp
  src/ros/panorama_cache.cpp
  src/ros/match_image.cpp
  src/ros/loop_closure_messages.cpp
  src/ros/loop_markers.cpp
  # LIO-SAM's external loop closures (issue 20)
  src/ros/lio_sam_bridge.cpp
)
# Generated message headers (devel/include) as SYSTEM: they are not ours to warn about.
target_include_directories(ilc_ros SYSTEM PUBLIC ${catkin_INCLUDE_DIRS}
  ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(ilc_ros PUBLIC ilc_io ${catkin_LIBRARIES})
add_dependencies(ilc_ros ${PROJECT_NAME}_generate_messages_cpp)
ilc_target_warnings(ilc_ros)
# Bags, for the tools and tests (not the nodelet): rosbag::View reading of clouds, tf and
# odometry, and writing simulated drives (hence the simulator).
add_library(ilc_rosbag src/ros/bag_reader.cpp src/ros/bag_writer.cpp src/ros/bag_poses.cpp)
target_link_libraries(ilc_rosbag PUBLIC ilc_ros ilc_sim)
ilc_target_warnings(ilc_rosbag)
target_sources(ilc PRIVATE src/tools/bag_io_ros.cpp)
target_link_libraries(ilc ilc_rosbag)

# The nodelet (issue 7): one plugin library (nodelet_plugins.xml names lib/libilc_nodelet) and
# the standalone node, which loads the same class through nodelet::Loader.
add_library(ilc_nodelet SHARED src/ros/loop_closure_nodelet.cpp)
target_link_libraries(ilc_nodelet PUBLIC ilc_ros)
ilc_target_warnings(ilc_nodelet)
if(ILC_DYNAMIC_RECONFIGURE)
  target_compile_definitions(ilc_nodelet PRIVATE ILC_HAVE_DYNAMIC_RECONFIGURE)
  target_include_directories(ilc_nodelet SYSTEM PRIVATE ${dynamic_reconfigure_INCLUDE_DIRS})
  target_link_libraries(ilc_nodelet PRIVATE ${dynamic_reconfigure_LIBRARIES})
  add_dependencies(ilc_nodelet ${PROJECT_NAME}_gencfg)
endif()
# pcl_ros moves the published local map into the fixed frame (pcl_ros::transformPointCloud with
# the tf2 buffer). Only its tf library is linked: find_package(pcl_ros) would link every PCL,
# VTK and OpenNI library into the nodelet. Without it the local map is published in the sensor
# frame.
find_path(ILC_PCL_ROS_INCLUDE_DIR pcl_ros/transforms.h HINTS ${catkin_INCLUDE_DIRS})
find_library(ILC_PCL_ROS_TF_LIBRARY pcl_ros_tf)
if(ILC_PCL_ROS_INCLUDE_DIR AND ILC_PCL_ROS_TF_LIBRARY)
  target_compile_definitions(ilc_nodelet PRIVATE ILC_HAVE_PCL_ROS)
  target_include_directories(ilc_nodelet SYSTEM PRIVATE ${ILC_PCL_ROS_INCLUDE_DIR} ${PCL_INCLUDE_DIR})
  target_link_libraries(ilc_nodelet PRIVATE ${ILC_PCL_ROS_TF_LIBRARY})
else()
  message(STATUS "pcl_ros not found: the nodelet publishes local_map in the sensor frame")
endif()
add_executable(loop_closure_node src/ros/loop_closure_node.cpp)
target_link_libraries(loop_closure_node ilc_ros)
ilc_target_warnings(loop_closure_node)
# The reference pose-graph backend as a node (issue 18): loop_closures + tf -> path, map -> odom.
add_executable(pose_graph_node src/ros/pose_graph_node.cpp)
target_link_libraries(pose_graph_node ilc_ros ilc_backend)
ilc_target_warnings(pose_graph_node)
# LIO-SAM / LVI-SAM / liorf (issue 20): loop_closures -> lio_loop/loop_closure_detection.
add_executable(lio_sam_bridge src/ros/lio_sam_bridge_node.cpp)
target_link_libraries(lio_sam_bridge ilc_ros)
ilc_target_warnings(lio_sam_bridge)

# Measurement programs that need ROS (bags): they print tables, they are not tests.
if(ILC_BUILD_BENCHMARKS)
  add_executable(study_intensity_mapping benchmark/study_intensity_mapping.cpp)
  target_link_libraries(study_intensity_mapping ilc_rosbag ilc_test_support)
  ilc_target_warnings(study_intensity_mapping)
  # simulator (issue 8): simulated vs real panoramas (doc/simulator.md).
  add_executable(study_simulator benchmark/study_simulator.cpp)
  target_link_libraries(study_simulator ilc_rosbag ilc_test_support)
  ilc_target_warnings(study_simulator)
  # nodelet (issue 7): publish -> LoopClosureArray latency at 10 Hz (scripts/measure_latency.sh).
  add_executable(nodelet_latency benchmark/nodelet_latency.cpp)
  target_link_libraries(nodelet_latency ilc_ros)
  add_dependencies(nodelet_latency ilc_nodelet)
  ilc_target_warnings(nodelet_latency)
endif()

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # ROS glue tests: PointCloud2 messages built directly, real bags read with rosbag (no ros::init).
  foreach(name pointcloud2_conversion real_scans_bags features_real_bags)
    catkin_add_gtest(test_${name} test/ros/test_${name}.cpp)
    target_link_libraries(test_${name} ilc_rosbag ilc_test_support ${GTEST_MAIN_LIBRARIES})
    target_include_directories(test_${name} SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
    ilc_target_warnings(test_${name})
  endforeach()
  # nodelet (issue 7): its parts, without a ROS master.
  foreach(name parameter_conversion nodelet_options scan_queue timing_window panorama_cache
               match_image loop_markers loop_closure_messages lio_sam_bridge)
    catkin_add_gtest(test_${name} test/ros/test_${name}.cpp)
    target_link_libraries(test_${name} ilc_rosbag ilc_test_support ${GTEST_MAIN_LIBRARIES})
    ilc_target_warnings(test_${name})
  endforeach()
  # Every class of nodelet_plugins.xml loads through pluginlib (package.xml's export).
  catkin_add_gtest(test_nodelet_plugins test/ros/test_nodelet_plugins.cpp)
  target_link_libraries(test_nodelet_plugins ilc_test_support ${catkin_LIBRARIES}
    ${GTEST_MAIN_LIBRARIES})
  target_include_directories(test_nodelet_plugins SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  add_dependencies(test_nodelet_plugins ilc_nodelet)
  ilc_target_warnings(test_nodelet_plugins)
  catkin_add_gtest(test_ilc_cli test/ros/test_ilc_cli.cpp)
  target_link_libraries(test_ilc_cli ilc_test_support nlohmann_json::nlohmann_json
    ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_ilc_cli PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_ilc_cli ilc)
  ilc_target_warnings(test_ilc_cli)
  # simulator (issue 8): bag writing and `ilc simulate`.
  catkin_add_gtest(test_bag_writer test/ros/test_bag_writer.cpp)
  target_link_libraries(test_bag_writer ilc_rosbag ilc_test_support nlohmann_json::nlohmann_json
    ${GTEST_MAIN_LIBRARIES})
  target_include_directories(test_bag_writer SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  ilc_target_warnings(test_bag_writer)
  # The poses a bag carries (tf, nav_msgs/Odometry) and `ilc detect`'s use of them (issue 20).
  catkin_add_gtest(test_bag_poses test/ros/test_bag_poses.cpp)
  target_link_libraries(test_bag_poses ilc_rosbag ilc_test_support nlohmann_json::nlohmann_json
    ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_bag_poses PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_bag_poses ilc)
  ilc_target_warnings(test_bag_poses)
  catkin_add_gtest(test_simulate_cli test/ros/test_simulate_cli.cpp)
  target_link_libraries(test_simulate_cli ilc_rosbag ilc_test_support nlohmann_json::nlohmann_json
    ${GTEST_MAIN_LIBRARIES})
  target_include_directories(test_simulate_cli SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_compile_definitions(test_simulate_cli PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_simulate_cli ilc)
  ilc_target_warnings(test_simulate_cli)
  # evaluation (issue 9): `ilc evaluate` on a simulated drive and on the KITTI scans.
  catkin_add_gtest(test_evaluate_cli test/ros/test_evaluate_cli.cpp)
  target_link_libraries(test_evaluate_cli ilc_test_support nlohmann_json::nlohmann_json
    ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_evaluate_cli PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_evaluate_cli ilc)
  ilc_target_warnings(test_evaluate_cli)
  # `ilc detect` on a simulated drive, with a database on a disk that fills (issue 25).
  catkin_add_gtest(test_detect_cli test/ros/test_detect_cli.cpp)
  target_link_libraries(test_detect_cli ilc_test_support nlohmann_json::nlohmann_json
    ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_detect_cli PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_detect_cli ilc)
  ilc_target_warnings(test_detect_cli)

  # nodelet (issue 7): rostests of the nodelet in a manager and of the standalone node, fed by
  # `rosbag play` (real bags, and simulated revisits written at test time).
  add_library(ilc_rostest_support STATIC
    test/rostest/rostest_support.cpp
    test/rostest/revisit_bags.cpp
    test/rostest/revisit_checks.cpp)
  target_include_directories(ilc_rostest_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/test/rostest)
  target_include_directories(ilc_rostest_support SYSTEM PUBLIC ${GTEST_INCLUDE_DIRS})
  target_link_libraries(ilc_rostest_support PUBLIC ilc_rosbag ilc_test_support)
  target_compile_definitions(ilc_rostest_support PRIVATE
    ILC_DEVEL_BIN_DIR="${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}")
  ilc_target_warnings(ilc_rostest_support)
  foreach(name real_bags revisit malformed persistence rviz backend lio_sam keyframe_flow
               velodyne_layouts)
    add_rostest_gtest(test_${name} test/rostest/${name}.test test/rostest/test_${name}.cpp)
    target_link_libraries(test_${name} ilc_rostest_support)
    add_dependencies(test_${name} ilc_nodelet loop_closure_node pose_graph_node lio_sam_bridge)
    ilc_target_warnings(test_${name})
  endforeach()
  # backend.test with the odometry of a robot base and the sensor's mounting in /tf_static.
  add_rostest_gtest(test_backend_base_frame test/rostest/backend_base_frame.test
    test/rostest/test_backend.cpp)
  target_link_libraries(test_backend_base_frame ilc_rostest_support)
  add_dependencies(test_backend_base_frame ilc_nodelet pose_graph_node)
  ilc_target_warnings(test_backend_base_frame)
  # `ilc detect` gives the nodelet's keyframes and closures on one drive (issue 20).
  add_rostest_gtest(test_detect_matches_nodelet test/rostest/detect_matches_nodelet.test
    test/rostest/test_detect_matches_nodelet.cpp)
  target_link_libraries(test_detect_matches_nodelet ilc_rostest_support)
  target_compile_definitions(test_detect_matches_nodelet PRIVATE ILC_BINARY="$<TARGET_FILE:ilc>")
  add_dependencies(test_detect_matches_nodelet ilc_nodelet ilc)
  ilc_target_warnings(test_detect_matches_nodelet)
  # The nodelet's thresholds at run time (issue 20): only with dynamic_reconfigure.
  if(ILC_DYNAMIC_RECONFIGURE)
    add_rostest_gtest(test_reconfigure test/rostest/reconfigure.test
      test/rostest/test_reconfigure.cpp)
    target_link_libraries(test_reconfigure ilc_rostest_support)
    target_include_directories(test_reconfigure SYSTEM PRIVATE ${dynamic_reconfigure_INCLUDE_DIRS})
    add_dependencies(test_reconfigure ilc_nodelet)
    ilc_target_warnings(test_reconfigure)
  endif()
  # Local maps of a VLP-16 in the nodelet (issue 19).
  add_rostest_gtest(test_local_map_nodelet test/rostest/local_map.test
    test/rostest/test_local_map_nodelet.cpp)
  target_link_libraries(test_local_map_nodelet ilc_rostest_support)
  add_dependencies(test_local_map_nodelet ilc_nodelet)
  if(ILC_PCL_ROS_INCLUDE_DIR AND ILC_PCL_ROS_TF_LIBRARY)
    target_compile_definitions(test_local_map_nodelet PRIVATE ILC_HAVE_PCL_ROS)
  endif()
  ilc_target_warnings(test_local_map_nodelet)
  add_executable(make_revisit_bags test/rostest/make_revisit_bags.cpp)
  target_link_libraries(make_revisit_bags ilc_rostest_support)
  ilc_target_warnings(make_revisit_bags)

  # The nodelet carries no simulator, evaluation, backend or bag code (doc/architecture.md).
  add_test(NAME nodelet_links_only_runtime_code
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/check_nodelet_links.sh ${CATKIN_DEVEL_PREFIX}/lib)

  # Every launch file parses and names existing packages, nodes and files.
  find_package(roslaunch REQUIRED)
  roslaunch_add_file_check(launch/loop_closure.launch)
  roslaunch_add_file_check(launch/loop_closure.launch standalone:=true)
  roslaunch_add_file_check(launch/ouster.launch)
  roslaunch_add_file_check(launch/ouster.launch legacy:=true)
  roslaunch_add_file_check(launch/velodyne.launch)
  roslaunch_add_file_check(launch/lio_sam.launch)
  roslaunch_add_file_check(launch/bag_playback.launch bag:=/tmp/recording.bag rviz:=false)
  roslaunch_add_file_check(launch/bag_playback.launch bag:=/tmp/recording.bag rviz:=false
    keep_alive:=true)
  # With rviz installed (scripts/setup.sh --gui), also the variants that start it.
  find_program(ILC_RVIZ_PROGRAM rviz)
  if(ILC_RVIZ_PROGRAM)
    roslaunch_add_file_check(launch/bag_playback.launch bag:=/tmp/recording.bag)
    roslaunch_add_file_check(launch/loop_closure.launch rviz:=true)
  endif()
endif()

if(ILC_BUILD_FUZZERS)
  add_executable(fuzz_pointcloud2 test/fuzz/fuzz_pointcloud2.cpp)
  target_compile_options(fuzz_pointcloud2 PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_pointcloud2 PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_pointcloud2 ilc_ros)
  add_executable(fuzz_decoders test/fuzz/fuzz_decoders.cpp)
  target_compile_options(fuzz_decoders PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_decoders PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_decoders ilc_store)
endif()

install(TARGETS ${ILC_CORE_LIBRARIES} ilc_ros ilc_rosbag ilc_nodelet
  ARCHIVE DESTINATION ${ILC_LIB_DESTINATION}
  LIBRARY DESTINATION ${ILC_LIB_DESTINATION})
install(TARGETS ilc loop_closure_node pose_graph_node lio_sam_bridge
  RUNTIME DESTINATION ${ILC_BIN_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION share/${PROJECT_NAME})
install(DIRECTORY include/ DESTINATION include)
install(DIRECTORY launch config DESTINATION share/${PROJECT_NAME})
