#pragma once
/// @file closures_csv.h
/// @brief The rows of the closures.csv that `ilc detect` writes (ids, stamps, inliers and the
/// transform of each closure), for tests that compare them with another run or the truth.

#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace ilc {
namespace test {

struct CsvClosure {
  uint64_t query_id = 0, match_id = 0;
  double query_stamp = 0.0, match_stamp = 0.0;
  int inliers = 0;
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  ///< query in match
};

/// @brief The closures of @p path in order; throws std::runtime_error for a short row.
inline std::vector<CsvClosure> readClosuresCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read '" + path + "'");
  std::vector<CsvClosure> out;
  std::string line;
  std::getline(f, line);  // header: query_id,query_stamp,query_session,match_id,...
  while (std::getline(f, line)) {
    std::vector<double> v;
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) v.push_back(std::stod(cell));
    if (v.size() < 17) throw std::runtime_error("short row in '" + path + "': " + line);
    CsvClosure c;
    c.query_id = static_cast<uint64_t>(v[0]);
    c.query_stamp = v[1];
    c.match_id = static_cast<uint64_t>(v[3]);
    c.match_stamp = v[4];
    c.inliers = static_cast<int>(v[8]);
    c.transform.translation() = Eigen::Vector3d(v[10], v[11], v[12]);
    c.transform.linear() =
        Eigen::Quaterniond(v[16], v[13], v[14], v[15]).normalized().toRotationMatrix();
    out.push_back(c);
  }
  return out;
}

}  // namespace test
}  // namespace ilc
