# Standalone clang build of the libFuzzer target (see .ci/run): the conversion and projection
# sources are compiled here with coverage instrumentation and ASan+UBSan.
cmake_minimum_required(VERSION 3.16)
project(ilc_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(ILC ${CMAKE_CURRENT_SOURCE_DIR}/../..)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(roscpp_serialization REQUIRED)
find_package(sensor_msgs REQUIRED)
add_executable(fuzz_pointcloud2
  fuzz_pointcloud2.cpp
  ${ILC}/src/ros/pointcloud2_conversion.cpp
  ${ILC}/src/image/cloud_decoder.cpp
  ${ILC}/src/image/point_buffer.cpp
  ${ILC}/src/image/projection_config.cpp
  ${ILC}/src/image/spherical_projection.cpp
  ${ILC}/src/image/row_filling.cpp
  ${ILC}/src/image/intensity_mapping.cpp
  ${ILC}/src/image/panorama.cpp
  ${ILC}/src/image/panorama_builder.cpp)
target_include_directories(fuzz_pointcloud2 PRIVATE ${ILC}/include)
target_include_directories(fuzz_pointcloud2 SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS}
  ${roscpp_serialization_INCLUDE_DIRS} ${sensor_msgs_INCLUDE_DIRS})
target_compile_options(fuzz_pointcloud2 PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
  -fno-sanitize-recover=undefined)
target_link_options(fuzz_pointcloud2 PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_pointcloud2 ${OpenCV_LIBS} ${roscpp_serialization_LIBRARIES})

# The decoders of what is read back from disk (keyframe rows, index snapshots, HBST trees, BoW
# vocabularies).
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc features2d)
find_package(Eigen3 REQUIRED)
file(GLOB ILC_INDEX_SOURCES ${ILC}/src/index/hbst/*.cpp ${ILC}/src/index/bow/*.cpp)
add_executable(fuzz_decoders
  fuzz_decoders.cpp
  ${ILC}/src/common/binary_io.cpp
  ${ILC}/src/common/statistics.cpp
  ${ILC}/src/features/descriptor_format.cpp
  ${ILC}/src/features/bev_features.cpp
  ${ILC}/src/image/bev_image.cpp
  ${ILC}/src/store/keyframe_store.cpp
  ${ILC}/src/store/database_snapshot.cpp
  ${ILC_INDEX_SOURCES})
target_include_directories(fuzz_decoders PRIVATE ${ILC}/include)
target_include_directories(fuzz_decoders SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS}
  ${EIGEN3_INCLUDE_DIRS})
target_compile_options(fuzz_decoders PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined
  -fno-sanitize-recover=undefined)
target_link_options(fuzz_decoders PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_decoders ${OpenCV_LIBS} ZLIB::ZLIB SQLite::SQLite3)
