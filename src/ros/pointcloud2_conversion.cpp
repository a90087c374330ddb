#include "intensity_loop_closure/ros/pointcloud2_conversion.h"

#include <cstring>

#include <sensor_msgs/PointField.h>

namespace ilc {

RawCloud rawCloudOf(const sensor_msgs::PointCloud2& msg) {
  RawCloud cloud;
  cloud.fields.reserve(msg.fields.size());
  for (const auto& f : msg.fields) {
    CloudField field;
    field.name = f.name;
    field.offset = f.offset;
    field.datatype = f.datatype;
    field.count = f.count;
    cloud.fields.push_back(field);
  }
  cloud.height = msg.height;
  cloud.width = msg.width;
  cloud.point_step = msg.point_step;
  cloud.row_step = msg.row_step;
  cloud.is_bigendian = msg.is_bigendian != 0;
  cloud.data = msg.data.data();
  cloud.data_size = msg.data.size();
  return cloud;
}

PointBuffer fromPointCloud2(const sensor_msgs::PointCloud2& msg, const DecodeOptions& options,
                            DecodeStats* stats) {
  DecodeOptions with_stamp = options;
  with_stamp.stamp = msg.header.stamp.toSec();  // for absolute per-point times
  return decodeCloud(rawCloudOf(msg), with_stamp, stats);
}

sensor_msgs::PointCloud2 toXyziCloud(const PointBuffer& points, const std_msgs::Header& header) {
  sensor_msgs::PointCloud2 msg;
  msg.header = header;
  const char* names[] = {"x", "y", "z", "intensity"};
  for (uint32_t k = 0; k < 4; ++k) {
    sensor_msgs::PointField f;
    f.name = names[k];
    f.offset = 4 * k;
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    msg.fields.push_back(f);
  }
  msg.point_step = 16;
  msg.is_bigendian = false;
  msg.is_dense = true;
  msg.height = 1;
  std::size_t n = 0;
  for (std::size_t i = 0; i < points.size(); ++i) n += points.valid.empty() || points.valid[i];
  msg.width = static_cast<uint32_t>(n);
  msg.row_step = msg.point_step * msg.width;
  msg.data.resize(static_cast<std::size_t>(msg.row_step));
  uint8_t* out = msg.data.data();
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points.valid.empty() && !points.valid[i]) continue;
    const float v[4] = {points.x[i], points.y[i], points.z[i], points.intensity[i]};
    std::memcpy(out, v, sizeof(v));  // host order: little-endian, as is_bigendian says
    out += sizeof(v);
  }
  return msg;
}

}  // namespace ilc
