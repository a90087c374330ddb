#include "intensity_loop_closure/ros/loop_markers.h"

#include <map>

namespace ilc {
namespace {

std_msgs::ColorRGBA sessionColour(uint32_t session) {
  // Distinct hues for the first sessions, then repeating.
  static const float kColours[][3] = {{0.2f, 0.6f, 1.0f}, {1.0f, 0.6f, 0.1f}, {0.3f, 0.9f, 0.3f},
                                      {0.9f, 0.3f, 0.9f}, {0.9f, 0.9f, 0.2f}, {0.3f, 0.9f, 0.9f}};
  constexpr uint32_t kCount = sizeof(kColours) / sizeof(kColours[0]);
  const auto& c = kColours[(session + kCount - 1) % kCount];  // session 1: the first colour
  std_msgs::ColorRGBA colour;
  colour.r = c[0];
  colour.g = c[1];
  colour.b = c[2];
  colour.a = 1.0f;
  return colour;
}

geometry_msgs::Point toPoint(const Eigen::Vector3d& p) {
  geometry_msgs::Point q;
  q.x = p.x();
  q.y = p.y();
  q.z = p.z();
  return q;
}

visualization_msgs::Marker makeMarker(const std::string& frame, const ros::Time& stamp,
                                      const std::string& ns, int id, int type, double scale) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = scale;
  return m;
}

}  // namespace

visualization_msgs::MarkerArray buildLoopMarkers(
    const std::vector<MarkerKeyframe>& keyframes,
    const std::vector<std::pair<uint64_t, uint64_t>>& loop_edges, const std::string& frame,
    const ros::Time& stamp) {
  visualization_msgs::MarkerArray out;
  std::map<uint32_t, std::vector<geometry_msgs::Point>> by_session;
  const MarkerKeyframe* latest = nullptr;
  for (const MarkerKeyframe& k : keyframes) {
    if (!k.position) continue;
    by_session[k.session].push_back(toPoint(*k.position));
    latest = &k;
  }
  for (const auto& [session, points] : by_session) {
    const int id = static_cast<int>(session);
    visualization_msgs::Marker dots = makeMarker(frame, stamp, kKeyframeMarkers, id,
                                                 visualization_msgs::Marker::SPHERE_LIST, 0.5);
    dots.color = sessionColour(session);
    dots.points = points;
    out.markers.push_back(dots);
    if (points.size() >= 2) {
      visualization_msgs::Marker line = makeMarker(frame, stamp, kTrajectoryMarkers, id,
                                                   visualization_msgs::Marker::LINE_STRIP, 0.1);
      line.color = sessionColour(session);
      line.color.a = 0.6f;
      line.points = points;
      out.markers.push_back(line);
    }
  }
  visualization_msgs::Marker edges =
      makeMarker(frame, stamp, kLoopMarkers, 0, visualization_msgs::Marker::LINE_LIST, 0.25);
  edges.color.r = 1.0f;
  edges.color.g = 0.1f;
  edges.color.b = 0.1f;
  edges.color.a = 1.0f;
  for (const auto& [query, match] : loop_edges) {
    if (query >= keyframes.size() || match >= keyframes.size()) continue;
    const auto& a = keyframes[query].position;
    const auto& b = keyframes[match].position;
    if (!a || !b) continue;
    edges.points.push_back(toPoint(*a));
    edges.points.push_back(toPoint(*b));
  }
  if (!edges.points.empty()) out.markers.push_back(edges);
  if (latest != nullptr) {
    visualization_msgs::Marker now =
        makeMarker(frame, stamp, kLatestMarker, 0, visualization_msgs::Marker::SPHERE, 1.5);
    now.pose.position = toPoint(*latest->position);
    now.color = sessionColour(latest->session);
    out.markers.push_back(now);
  }
  return out;
}

}  // namespace ilc
