#include "intensity_loop_closure/ros/pointcloud2_conversion.h"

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

}  // namespace ilc
