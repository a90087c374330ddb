#pragma once
/// @file pointcloud2_conversion.h
/// @brief sensor_msgs/PointCloud2 to the core's PointBuffer (ouster_ros, velodyne_pointcloud and
/// plain xyz+intensity layouts), through the core's field decoder.

#include <sensor_msgs/PointCloud2.h>

#include "intensity_loop_closure/image/cloud_decoder.h"
#include "intensity_loop_closure/image/point_buffer.h"

namespace ilc {

/// @brief The field layout of @p msg as the core's RawCloud (points into msg.data).
RawCloud rawCloudOf(const sensor_msgs::PointCloud2& msg);

/// @brief Converts a PointCloud2. Throws CloudError (with a code for counting) naming the
/// problem: missing x/y/z or intensity field, unsupported datatypes, data size inconsistent with
/// the layout, empty or all-invalid clouds, big-endian data.
PointBuffer fromPointCloud2(const sensor_msgs::PointCloud2& msg, const DecodeOptions& options,
                            DecodeStats* stats = nullptr);

/// @brief A PointCloud2 of the valid points of @p points: float32 x, y, z and intensity, dense,
/// unorganised (e.g. a local map for rviz).
sensor_msgs::PointCloud2 toXyziCloud(const PointBuffer& points, const std_msgs::Header& header);

}  // namespace ilc
