#pragma once
/// @file cloud_decoder.h
/// @brief Decoding a field-described point cloud (the layout of sensor_msgs/PointCloud2 and of
/// PCD files, without their types) into a PointBuffer, with a clear error for every bad input.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "intensity_loop_closure/image/point_buffer.h"

namespace ilc {

/// @brief Field datatypes, numbered as sensor_msgs/PointField.
enum class FieldType : uint8_t {
  kInt8 = 1,
  kUint8 = 2,
  kInt16 = 3,
  kUint16 = 4,
  kInt32 = 5,
  kUint32 = 6,
  kFloat32 = 7,
  kFloat64 = 8,
};

/// @brief Bytes of one element of @p type, 0 for an unknown type.
std::size_t fieldTypeSize(uint8_t type);

/// @brief One field of a point record.
struct CloudField {
  std::string name;
  uint32_t offset = 0;   ///< bytes from the start of the point record
  uint8_t datatype = 0;  ///< FieldType value
  uint32_t count = 1;    ///< elements (only the first is read)
};

/// @brief A non-owning description of a packed point cloud.
struct RawCloud {
  std::vector<CloudField> fields;
  uint32_t height = 0;      ///< rows (1 when unorganised)
  uint32_t width = 0;       ///< points per row
  uint32_t point_step = 0;  ///< bytes per point
  uint32_t row_step = 0;    ///< bytes per row
  bool is_bigendian = false;
  const uint8_t* data = nullptr;
  std::size_t data_size = 0;  ///< bytes at data
};

/// @brief What went wrong with a cloud (for counting rejected scans by cause).
enum class CloudErrorCode {
  kEmpty,            ///< no points
  kMissingField,     ///< x, y, z or the intensity field is absent
  kUnsupportedType,  ///< a field has an unknown datatype, or one not usable for it
  kBadLayout,        ///< a field does not fit in point_step, or row_step < width * point_step
  kSizeMismatch,     ///< data size is not row_step * height
  kBigEndian,        ///< big-endian data is not supported
  kNoValidPoints,    ///< every point is NaN, infinite or marked invalid
};

/// @brief Short name of an error code ("empty", "missing_field", ...).
std::string toString(CloudErrorCode code);

/// @brief A cloud that cannot be used; what() names the problem.
class CloudError : public std::runtime_error {
 public:
  CloudError(CloudErrorCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  CloudErrorCode code() const { return code_; }

 private:
  CloudErrorCode code_;
};

/// @brief Which fields to read.
struct DecodeOptions {
  std::string intensity_field = "intensity";  ///< e.g. "reflectivity" on Ouster
  std::string ring_field = "ring";            ///< read when present (and use_ring)
  bool use_ring = true;                       ///< read the ring field when the cloud has it
  bool require_intensity = true;  ///< false: a cloud without the field decodes with intensity 0
  /// Per-point time: "auto" reads the first of "t" (ouster_ros, nanoseconds), "time"
  /// (velodyne_pointcloud, seconds) and "timestamp" (e.g. Hesai, absolute seconds) that the
  /// cloud has; a field name reads that one; "none" reads none. Integer fields are nanoseconds,
  /// floating-point ones seconds; seconds above 1e6 are absolute and taken relative to @ref stamp.
  std::string time_field = "auto";
  double stamp = 0.0;  ///< seconds: the cloud's header stamp, for absolute per-point times
};

/// @brief Counts from one decode.
struct DecodeStats {
  std::size_t points = 0;          ///< points in the cloud
  std::size_t invalid_points = 0;  ///< NaN or infinite x/y/z/intensity (kept, marked invalid)
  bool has_ring = false;
  std::string time_field;  ///< the per-point time field read ("" = none)
};

/// @brief Decodes @p cloud. Organised clouds (height > 1) keep their layout; invalid points are
/// kept and marked invalid so that pixel positions stay right. Throws CloudError.
PointBuffer decodeCloud(const RawCloud& cloud, const DecodeOptions& options,
                        DecodeStats* stats = nullptr);

}  // namespace ilc
