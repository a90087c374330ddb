#include "intensity_loop_closure/image/cloud_decoder.h"

#include <cmath>
#include <cstring>

namespace ilc {
namespace {

/// Reads element 0 of a field of a point record as double.
double readAsDouble(const uint8_t* p, uint8_t type) {
  switch (static_cast<FieldType>(type)) {
    case FieldType::kInt8: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case FieldType::kUint8:
      return *p;
    case FieldType::kInt16: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case FieldType::kUint16: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case FieldType::kInt32: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case FieldType::kUint32: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case FieldType::kFloat32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case FieldType::kFloat64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
  }
  return 0.0;
}

const CloudField* findField(const RawCloud& cloud, const std::string& name) {
  for (const auto& f : cloud.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

std::string fieldList(const RawCloud& cloud) {
  std::string names;
  for (const auto& f : cloud.fields) names += (names.empty() ? "" : ", ") + f.name;
  return names.empty() ? "none" : names;
}

void checkField(const RawCloud& cloud, const CloudField& f) {
  const std::size_t size = fieldTypeSize(f.datatype);
  if (size == 0) {
    throw CloudError(CloudErrorCode::kUnsupportedType,
                     "field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype) +
                         " (sensor_msgs/PointField types are 1..8)");
  }
  if (f.count == 0) {
    throw CloudError(CloudErrorCode::kBadLayout, "field '" + f.name + "' has count 0");
  }
  if (static_cast<uint64_t>(f.offset) + size > cloud.point_step) {
    throw CloudError(CloudErrorCode::kBadLayout,
                     "field '" + f.name + "' at offset " + std::to_string(f.offset) + " (" +
                         std::to_string(size) + " bytes) does not fit in point_step " +
                         std::to_string(cloud.point_step));
  }
}

const CloudField& requireField(const RawCloud& cloud, const std::string& name) {
  const CloudField* f = findField(cloud, name);
  if (f == nullptr) {
    throw CloudError(CloudErrorCode::kMissingField,
                     "cloud has no '" + name + "' field (fields: " + fieldList(cloud) + ")");
  }
  checkField(cloud, *f);
  return *f;
}

}  // namespace

std::size_t fieldTypeSize(uint8_t type) {
  switch (type) {
    case 1:
    case 2:
      return 1;
    case 3:
    case 4:
      return 2;
    case 5:
    case 6:
    case 7:
      return 4;
    case 8:
      return 8;
    default:
      return 0;
  }
}

std::string toString(CloudErrorCode code) {
  switch (code) {
    case CloudErrorCode::kEmpty:
      return "empty";
    case CloudErrorCode::kMissingField:
      return "missing_field";
    case CloudErrorCode::kUnsupportedType:
      return "unsupported_type";
    case CloudErrorCode::kBadLayout:
      return "bad_layout";
    case CloudErrorCode::kSizeMismatch:
      return "size_mismatch";
    case CloudErrorCode::kBigEndian:
      return "big_endian";
    case CloudErrorCode::kNoValidPoints:
      return "no_valid_points";
  }
  return "unknown";
}

PointBuffer decodeCloud(const RawCloud& cloud, const DecodeOptions& options, DecodeStats* stats) {
  const uint64_t n = static_cast<uint64_t>(cloud.width) * cloud.height;
  if (n == 0) {
    throw CloudError(CloudErrorCode::kEmpty, "cloud is empty (width " +
                                                 std::to_string(cloud.width) + ", height " +
                                                 std::to_string(cloud.height) + ")");
  }
  if (cloud.is_bigendian) {
    throw CloudError(CloudErrorCode::kBigEndian,
                     "cloud is big-endian (is_bigendian = true); only little-endian data is "
                     "supported");
  }
  if (cloud.point_step == 0) {
    throw CloudError(CloudErrorCode::kBadLayout, "point_step is 0");
  }
  const CloudField& fx = requireField(cloud, "x");
  const CloudField& fy = requireField(cloud, "y");
  const CloudField& fz = requireField(cloud, "z");
  const CloudField* fi = findField(cloud, options.intensity_field);
  if (fi == nullptr && options.require_intensity) {
    throw CloudError(CloudErrorCode::kMissingField,
                     "cloud has no '" + options.intensity_field +
                         "' field for intensity (fields: " + fieldList(cloud) + ")");
  }
  if (fi != nullptr) checkField(cloud, *fi);
  const CloudField* fr = options.use_ring ? findField(cloud, options.ring_field) : nullptr;
  if (fr != nullptr) {
    checkField(cloud, *fr);
    const auto t = static_cast<FieldType>(fr->datatype);
    if (t == FieldType::kFloat32 || t == FieldType::kFloat64) {
      throw CloudError(CloudErrorCode::kUnsupportedType,
                       "ring field '" + fr->name + "' must have an integer datatype, not " +
                           (t == FieldType::kFloat32 ? "float32" : "float64"));
    }
  }
  const CloudField* ft = nullptr;
  if (options.time_field == "auto") {
    for (const char* name : {"t", "time", "timestamp"}) {
      if ((ft = findField(cloud, name)) != nullptr) break;
    }
  } else if (options.time_field != "none" && !options.time_field.empty()) {
    ft = findField(cloud, options.time_field);  // absent: the scan has no per-point times
  }
  if (ft != nullptr) checkField(cloud, *ft);
  const uint64_t min_row = static_cast<uint64_t>(cloud.width) * cloud.point_step;
  if (cloud.row_step < min_row) {
    throw CloudError(CloudErrorCode::kBadLayout, "row_step " + std::to_string(cloud.row_step) +
                                                     " is less than width * "
                                                     "point_step = " +
                                                     std::to_string(min_row));
  }
  const uint64_t expected = static_cast<uint64_t>(cloud.row_step) * cloud.height;
  if (cloud.data == nullptr || cloud.data_size != expected) {
    throw CloudError(CloudErrorCode::kSizeMismatch,
                     "data holds " + std::to_string(cloud.data_size) +
                         " bytes but row_step * "
                         "height = " +
                         std::to_string(expected) + " (width " + std::to_string(cloud.width) +
                         ", height " + std::to_string(cloud.height) + ", point_step " +
                         std::to_string(cloud.point_step) + ")");
  }

  PointBuffer out;
  out.resize(static_cast<std::size_t>(n), fr != nullptr, false);
  out.height = cloud.height;
  out.width = cloud.width;
  DecodeStats local;
  local.points = static_cast<std::size_t>(n);
  local.has_ring = fr != nullptr;
  if (ft != nullptr) {
    out.time.resize(static_cast<std::size_t>(n));
    local.time_field = ft->name;
  }
  const bool time_seconds =
      ft != nullptr && (ft->datatype == static_cast<uint8_t>(FieldType::kFloat32) ||
                        ft->datatype == static_cast<uint8_t>(FieldType::kFloat64));
  // Absolute times (seconds since the epoch) are made relative to the stamp, or, without one,
  // to the first point, in double precision before they become floats.
  double time_origin = 0.0;
  if (time_seconds && cloud.data != nullptr && cloud.data_size >= cloud.point_step) {
    const double first = readAsDouble(cloud.data + ft->offset, ft->datatype);
    if (std::abs(first) > 1e6) time_origin = options.stamp > 0.0 ? options.stamp : first;
  }
  const bool xyz_float = fx.datatype == 7 && fy.datatype == 7 && fz.datatype == 7;
  const bool intensity_float = fi != nullptr && fi->datatype == 7;
  std::size_t valid = 0;
  std::size_t i = 0;
  for (uint32_t row = 0; row < cloud.height; ++row) {
    const uint8_t* rp = cloud.data + static_cast<std::size_t>(row) * cloud.row_step;
    for (uint32_t col = 0; col < cloud.width; ++col, ++i) {
      const uint8_t* p = rp + static_cast<std::size_t>(col) * cloud.point_step;
      float x, y, z;
      if (xyz_float) {  // the common case, without the type switch
        std::memcpy(&x, p + fx.offset, 4);
        std::memcpy(&y, p + fy.offset, 4);
        std::memcpy(&z, p + fz.offset, 4);
      } else {
        x = static_cast<float>(readAsDouble(p + fx.offset, fx.datatype));
        y = static_cast<float>(readAsDouble(p + fy.offset, fy.datatype));
        z = static_cast<float>(readAsDouble(p + fz.offset, fz.datatype));
      }
      float intensity = 0.0f;
      if (intensity_float) {
        std::memcpy(&intensity, p + fi->offset, 4);
      } else if (fi != nullptr) {
        intensity = static_cast<float>(readAsDouble(p + fi->offset, fi->datatype));
      }
      out.x[i] = x;
      out.y[i] = y;
      out.z[i] = z;
      out.intensity[i] = intensity;
      if (ft != nullptr) {
        const double t = readAsDouble(p + ft->offset, ft->datatype);
        out.time[i] = static_cast<float>(time_seconds ? t - time_origin : t * 1e-9);
      }
      if (fr != nullptr) {
        const double ring = readAsDouble(p + fr->offset, fr->datatype);
        out.ring[i] = ring < 0.0 || ring > 65535.0 ? uint16_t{65535} : static_cast<uint16_t>(ring);
      }
      const bool finite =
          std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && std::isfinite(intensity);
      out.valid[i] = finite ? 1 : 0;
      if (finite) {
        ++valid;
      } else {
        ++local.invalid_points;
      }
    }
  }
  if (stats != nullptr) *stats = local;
  if (valid == 0) {
    throw CloudError(CloudErrorCode::kNoValidPoints,
                     "all " + std::to_string(n) + " points are NaN or infinite");
  }
  return out;
}

}  // namespace ilc
