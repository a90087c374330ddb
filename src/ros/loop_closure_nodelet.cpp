#include "intensity_loop_closure/ros/loop_closure_nodelet.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>
#include <pluginlib/class_list_macros.hpp>
#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
#include <dynamic_reconfigure/server.h>

#include "intensity_loop_closure/ThresholdsConfig.h"
#endif
#ifdef ILC_HAVE_PCL_ROS
#include <pcl_ros/transforms.h>
#endif

#include "intensity_loop_closure/GetKeyframe.h"
#include "intensity_loop_closure/GetStatus.h"
#include "intensity_loop_closure/LoopClosureArray.h"
#include "intensity_loop_closure/ResetSession.h"
#include "intensity_loop_closure/SaveDatabase.h"
#include "intensity_loop_closure/StageTiming.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/image/local_map.h"
#include "intensity_loop_closure/image/panorama_builder.h"
#include "intensity_loop_closure/ros/loop_closure_messages.h"
#include "intensity_loop_closure/ros/loop_markers.h"
#include "intensity_loop_closure/ros/match_image.h"
#include "intensity_loop_closure/ros/nodelet_options.h"
#include "intensity_loop_closure/ros/panorama_cache.h"
#include "intensity_loop_closure/ros/parameter_conversion.h"
#include "intensity_loop_closure/ros/pointcloud2_conversion.h"
#include "intensity_loop_closure/ros/scan_queue.h"
#include "intensity_loop_closure/ros/timing_window.h"

namespace ilc {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// A scan handed from the subscriber callback to the worker.
struct QueuedScan {
  sensor_msgs::PointCloud2ConstPtr cloud;
  Clock::time_point arrival;
};

/// The stages reported by get_status, in order.
const char* const kStages[] = {"conversion",   "projection", "extraction", "query",
                               "verification", "insertion",  "total",      "latency"};
constexpr std::size_t kStageCount = sizeof(kStages) / sizeof(kStages[0]);

std::string describeCloud(const sensor_msgs::PointCloud2& msg) {
  std::ostringstream out;
  out << "PointCloud2 (frame '" << msg.header.frame_id << "', stamp " << msg.header.stamp << ", "
      << msg.height << "x" << msg.width << ")";
  return out.str();
}

#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
/// The detector's thresholds into @p c (the publishing switches stay as they are).
void putThresholds(const RuntimeThresholds& t, intensity_loop_closure::ThresholdsConfig& c) {
  c.min_score = t.min_score;
  c.top_k = t.top_k;
  c.min_inliers = t.min_inliers;
  c.bev_min_accept_inliers = t.bev_min_accept_inliers;
  c.max_closures_per_scan = t.max_closures_per_scan;
}

RuntimeThresholds thresholdsOf(const intensity_loop_closure::ThresholdsConfig& c) {
  RuntimeThresholds t;
  t.min_score = c.min_score;
  t.top_k = c.top_k;
  t.min_inliers = c.min_inliers;
  t.bev_min_accept_inliers = c.bev_min_accept_inliers;
  t.max_closures_per_scan = c.max_closures_per_scan;
  return t;
}
#endif

}  // namespace

/// Everything the nodelet runs; built in onInit (which fails when this constructor throws).
class LoopClosureNodelet::Impl {
 public:
  Impl(const std::string& name, ros::NodeHandle nh, ros::NodeHandle mt_nh,
       ros::NodeHandle private_nh);
  ~Impl();
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  /// For the NODELET_* logging macros.
  const std::string& getName() const { return name_; }

 private:
  void onCloud(const sensor_msgs::PointCloud2ConstPtr& msg);
  void workerLoop();
  void processScan(const QueuedScan& scan);
  void reject(const std::string& cause, const std::string& message);
  /// A problem with the cloud's size for the configured sensor, or "".
  std::string sizeProblem(const PointBuffer& points) const;
  /// The pose of the cloud's frame in fixed_frame at @p stamp, waiting up to @p timeout seconds.
  std::optional<Eigen::Isometry3d> lookupPose(const std::string& frame, const ros::Time& stamp,
                                              double timeout);
  /// The motion over the sweep that starts at @p reference, with pose @p pose there (from tf).
  std::optional<SweepMotion> sweepMotionAt(const std::string& frame, double reference,
                                           const Eigen::Isometry3d& pose);
  /// The local map's points (in the frame and at the time of @p header, the keyframe's), moved
  /// into fixed_frame with pcl_ros and tf when both are there.
  void publishLocalMap(const std_msgs::Header& header);
  void publishMatches(const DetectionResult& result, const std_msgs::Header& header,
                      const std::vector<cv::Point2f>& match_pixels);
  void publishMarkers(const ros::Time& stamp, bool force);

  bool onSave(intensity_loop_closure::SaveDatabase::Request& req,
              intensity_loop_closure::SaveDatabase::Response& res);
  bool onReset(intensity_loop_closure::ResetSession::Request& req,
               intensity_loop_closure::ResetSession::Response& res);
  bool onStatus(intensity_loop_closure::GetStatus::Request& req,
                intensity_loop_closure::GetStatus::Response& res);
  bool onKeyframe(intensity_loop_closure::GetKeyframe::Request& req,
                  intensity_loop_closure::GetKeyframe::Response& res);
#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
  /// dynamic_reconfigure on ~reconfigure: the thresholds and publishing switches, from the next
  /// scan on; a refused value is put back to the one in use.
  void startReconfigure(ros::NodeHandle private_nh, ros::NodeHandle mt_nh);
  void onReconfigure(intensity_loop_closure::ThresholdsConfig& config);
#endif

  std::string name_;
  NodeletSettings settings_;
  std::string extractor_name_, index_name_;

  // The detector is not thread-safe: the worker and the services take detector_mutex_.
  std::mutex detector_mutex_;
  std::unique_ptr<LoopDetector> detector_;

  ScanQueue<QueuedScan> queue_;
  std::thread worker_;

  ros::Subscriber cloud_sub_;
  ros::Publisher closures_pub_, markers_pub_, local_map_pub_;
  std::unique_ptr<image_transport::ImageTransport> image_transport_;
  image_transport::Publisher panorama_pub_, matches_pub_;
  ros::ServiceServer save_srv_, reset_srv_, status_srv_, keyframe_srv_;
  // Publishing switches: the options' at start-up, then dynamic_reconfigure's.
  std::atomic<bool> publish_panorama_{false}, publish_matches_{false}, publish_markers_{false};
#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<intensity_loop_closure::ThresholdsConfig>>
      reconfigure_;
#endif
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;

  // Worker-thread state.
  PanoramaCache panorama_cache_;
  std::vector<MarkerKeyframe> marker_keyframes_;
  std::vector<std::pair<uint64_t, uint64_t>> loop_edges_;
  Clock::time_point last_markers_{};
  bool tf_failing_ = false;
  std::optional<std::pair<double, Eigen::Isometry3d>> last_pose_;  ///< previous scan's, for deskew
  DeskewedScan deskewed_;
  std::optional<LocalMap> local_map_;  ///< sparse sensors: keyframe images from the last scans

  // Counters and timings, read by get_status (stats_mutex_).
  std::atomic<uint64_t> received_{0};
  mutable std::mutex stats_mutex_;
  uint64_t processed_ = 0, rejected_ = 0, errors_ = 0, loop_closures_ = 0;
  std::map<std::string, uint64_t> rejected_by_cause_;
  std::map<std::string, uint64_t> deskew_outcomes_;
  std::map<std::string, uint64_t> local_map_outcomes_;
  std::size_t local_map_scans_ = 0, local_map_points_ = 0, local_map_bytes_ = 0;
  std::string last_rejection_;
  DetectorStatus detector_status_;
  std::vector<TimingWindow> timings_;
};

LoopClosureNodelet::Impl::Impl(const std::string& name, ros::NodeHandle nh, ros::NodeHandle mt_nh,
                               ros::NodeHandle private_nh)
    : name_(name),
      settings_([&] {
        // The whole private namespace, as YAML: the same reader and checks as the YAML files.
        XmlRpc::XmlRpcValue params;
        if (!ros::param::get(private_nh.getNamespace(), params)) {
          params = XmlRpc::XmlRpcValue();
        }
        const YAML::Node node = params.getType() == XmlRpc::XmlRpcValue::TypeInvalid
                                    ? YAML::Node(YAML::NodeType::Map)
                                    : toYaml(params);
        return nodeletSettingsFromYaml(node, "parameter namespace " + private_nh.getNamespace());
      }()),
      queue_(static_cast<std::size_t>(settings_.options.queue_size)),
      panorama_cache_(
          settings_.options.publish_matches
              ? static_cast<std::size_t>(settings_.options.match_image_cache_mb * 1024.0 * 1024.0)
              : 0),
      timings_(kStageCount,
               TimingWindow(static_cast<std::size_t>(settings_.options.status_window))) {
  const NodeletOptions& o = settings_.options;
  const LoopDetectorConfig& dc = settings_.detector.detector;
  // The detector throttles its own warnings (one per write attempt under a growing back-off).
  // Its last lines come from its destructor, after ros::shutdown() has shut rosconsole down:
  // those go to stderr directly, so that "N keyframes not written" is never lost.
  detector_ = std::make_unique<LoopDetector>(
      dc,
      [this](const std::string& line) {
        if (ros::isShuttingDown()) {
          std::fprintf(stderr, "[ INFO] %s: %s\n", name_.c_str(), line.c_str());
        } else {
          NODELET_INFO("%s", line.c_str());
        }
      },
      [this](const std::string& line) {
        if (ros::isShuttingDown()) {
          std::fprintf(stderr, "[ WARN] %s: %s\n", name_.c_str(), line.c_str());
        } else {
          NODELET_WARN("%s", line.c_str());
        }
      });
  extractor_name_ = detector_->extractorName();
  index_name_ = toString(dc.index);
  detector_status_ = detector_->status();
  for (std::size_t id = 0; id < detector_->size(); ++id) {
    const StoredKeyframe& k = detector_->keyframe(id);
    MarkerKeyframe m;
    m.session = k.session;
    if (k.pose) m.position = k.pose->translation();
    marker_keyframes_.push_back(m);
  }

  closures_pub_ = nh.advertise<intensity_loop_closure::LoopClosureArray>("loop_closures", 10);
  markers_pub_ = nh.advertise<visualization_msgs::MarkerArray>("loop_markers", 1);
  image_transport_ = std::make_unique<image_transport::ImageTransport>(nh);
  panorama_pub_ = image_transport_->advertise("panorama", 1);
  matches_pub_ = image_transport_->advertise("matches", 1);
  const SensorPreset& preset = settings_.detector.preset;
  if (preset.local_map.enabled) {
    local_map_.emplace(preset.local_map, preset.projection);
    if (o.publish_local_map)
      local_map_pub_ = nh.advertise<sensor_msgs::PointCloud2>("local_map", 1);
    if (o.fixed_frame.empty()) {
      NODELET_WARN(
          "sensor %s forms keyframes from a local map of its last %d scans, which needs their "
          "poses: fixed_frame is not set, so every keyframe is rendered from its own scan alone",
          preset.name.c_str(), preset.local_map.scans);
    }
  }
  if (!o.fixed_frame.empty()) {
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh);
  }
  // Services on the multi-threaded queue: a call waiting for the detector never holds up the
  // subscriber callback.
  save_srv_ = mt_nh.advertiseService("save_database", &Impl::onSave, this);
  reset_srv_ = mt_nh.advertiseService("reset_session", &Impl::onReset, this);
  status_srv_ = mt_nh.advertiseService("get_status", &Impl::onStatus, this);
  keyframe_srv_ = mt_nh.advertiseService("get_keyframe", &Impl::onKeyframe, this);
  publish_panorama_ = o.publish_panorama;
  publish_matches_ = o.publish_matches;
  publish_markers_ = o.publish_markers;
#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
  startReconfigure(private_nh, mt_nh);
#endif

  // process_all: no drops in the transport either (0 = unbounded); the callback only queues.
  const uint32_t transport_queue =
      o.queue_policy == QueuePolicy::kProcessAll ? 0U : static_cast<uint32_t>(o.queue_size);
  cloud_sub_ = nh.subscribe("points", transport_queue, &Impl::onCloud, this,
                            ros::TransportHints().tcpNoDelay());
  const std::string db = dc.database_dir.empty() ? "in memory" : "'" + dc.database_dir + "'";
  NODELET_INFO(
      "loop closure on %s: sensor %s, %s + %s, database %s (%zu keyframes, session %u), queue "
      "%d (%s), fixed frame '%s'",
      cloud_sub_.getTopic().c_str(), settings_.detector.preset.name.c_str(),
      extractor_name_.c_str(), index_name_.c_str(), db.c_str(), detector_->size(),
      detector_->session(), o.queue_size, toString(o.queue_policy).c_str(), o.fixed_frame.c_str());
  if (o.fixed_frame.empty() && o.publish_markers) {
    NODELET_INFO("fixed_frame is not set: keyframes get no pose and loop_markers is not published");
  }
  // Last: nothing after this may throw (a joinable thread must not outlive a failed constructor).
  worker_ = std::thread(&Impl::workerLoop, this);
}

LoopClosureNodelet::Impl::~Impl() {
  cloud_sub_.shutdown();
  save_srv_.shutdown();
  reset_srv_.shutdown();
  status_srv_.shutdown();
  keyframe_srv_.shutdown();
#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
  reconfigure_.reset();  // its callback uses the detector
#endif
  // process_all: the scans already accepted are processed (and their keyframes stored) first.
  const bool drain = settings_.options.queue_policy == QueuePolicy::kProcessAll;
  const std::size_t left = queue_.close(drain);
  if (drain && left > 0) {
    std::fprintf(stderr, "[ INFO] %s: processing the %zu queued scans before shutting down\n",
                 name_.c_str(), left);
  }
  if (worker_.joinable()) worker_.join();
  std::lock_guard<std::mutex> lock(detector_mutex_);
  detector_.reset();  // writes the index snapshot of a read-write database
}

void LoopClosureNodelet::Impl::onCloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
  received_.fetch_add(1);
  const std::size_t dropped = queue_.push(QueuedScan{msg, Clock::now()});
  if (dropped > 0 && settings_.options.queue_policy == QueuePolicy::kProcessAll) {
    NODELET_WARN_THROTTLE(5.0,
                          "queue_policy process_all: the queue of %zu scans is full, the oldest "
                          "was dropped (%lu skipped so far); raise queue_size",
                          queue_.capacity(), static_cast<unsigned long>(queue_.dropped()));
  }
}

void LoopClosureNodelet::Impl::workerLoop() {
  QueuedScan scan;
  while (queue_.pop(scan)) {
    try {
      processScan(scan);
    } catch (const std::exception& e) {
      uint64_t errors = 0;
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        errors = ++errors_;
      }
      NODELET_ERROR_THROTTLE(5.0, "processing %s failed: %s (%lu failures so far)",
                             describeCloud(*scan.cloud).c_str(), e.what(),
                             static_cast<unsigned long>(errors));
    }
    scan.cloud.reset();
  }
}

void LoopClosureNodelet::Impl::reject(const std::string& cause, const std::string& message) {
  uint64_t count = 0;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    count = ++rejected_;
    ++rejected_by_cause_[cause];
    last_rejection_ = message;
  }
  NODELET_WARN_THROTTLE(5.0, "rejected %s (%lu rejected so far; the node keeps running)",
                        message.c_str(), static_cast<unsigned long>(count));
}

std::string LoopClosureNodelet::Impl::sizeProblem(const PointBuffer& points) const {
  // An organised cloud keeps its own layout on the organised path; a layout other than the
  // configured sensor's would put panoramas of another size into the database.
  const ProjectionConfig& p = settings_.detector.detector.projection;
  const bool organised_path = resolveProjectionMode(p, points.view()) == ProjectionMode::kOrganised;
  if (!organised_path || points.height <= 1) return "";
  if (static_cast<int>(points.height) == p.height && static_cast<int>(points.width) == p.width) {
    return "";
  }
  std::ostringstream out;
  out << "the organised cloud is " << points.height << "x" << points.width << " but sensor '"
      << settings_.detector.preset.name << "' makes " << p.height << "x" << p.width
      << " panoramas (set `sensor` or `projection.height`/`width`)";
  return out.str();
}

std::optional<Eigen::Isometry3d> LoopClosureNodelet::Impl::lookupPose(const std::string& frame,
                                                                      const ros::Time& stamp,
                                                                      double timeout) {
  const NodeletOptions& o = settings_.options;
  if (!tf_buffer_) return std::nullopt;
  try {
    const geometry_msgs::TransformStamped t =
        tf_buffer_->lookupTransform(o.fixed_frame, frame, stamp, ros::Duration(timeout));
    if (tf_failing_) {
      NODELET_INFO("tf: the pose of '%s' in '%s' is available again", frame.c_str(),
                   o.fixed_frame.c_str());
      tf_failing_ = false;
    }
    return fromTransformMsg(t.transform);
  } catch (const tf2::TransformException& e) {
    if (!tf_failing_) {
      NODELET_WARN(
          "tf: no pose of '%s' in fixed_frame '%s' at %.3f (%s); keyframes get no pose, scans "
          "are not deskewed and loop_markers are skipped until it is available",
          frame.c_str(), o.fixed_frame.c_str(), stamp.toSec(), e.what());
      tf_failing_ = true;
    }
    return std::nullopt;
  }
}

std::optional<SweepMotion> LoopClosureNodelet::Impl::sweepMotionAt(const std::string& frame,
                                                                   double reference,
                                                                   const Eigen::Isometry3d& pose) {
  const DeskewConfig& d = settings_.detector.detector.deskew;
  const std::string& fixed = settings_.options.fixed_frame;
  const double end = reference + d.sweep_period;
  // The pose at the end of the sweep when tf has it already (no wait: an odometry published at
  // the scan rate has it only with the next scan); else constant velocity from the previous
  // scan's pose.
  std::optional<SweepMotion> motion;
  if (tf_buffer_ && tf_buffer_->canTransform(fixed, frame, ros::Time(end))) {
    try {
      const geometry_msgs::TransformStamped t =
          tf_buffer_->lookupTransform(fixed, frame, ros::Time(end));
      motion = SweepMotion::between(pose, reference, fromTransformMsg(t.transform), end);
    } catch (const tf2::TransformException&) {
    }
  }
  if (!motion && last_pose_ && reference - last_pose_->first > 1e-3 &&
      reference - last_pose_->first <= 3.0 * d.sweep_period) {
    motion = SweepMotion::between(last_pose_->second, last_pose_->first, pose, reference);
  }
  last_pose_ = std::make_pair(reference, pose);
  return motion;
}

void LoopClosureNodelet::Impl::processScan(const QueuedScan& scan) {
  const sensor_msgs::PointCloud2& msg = *scan.cloud;
  const NodeletOptions& o = settings_.options;
  const Clock::time_point start = Clock::now();
  PointBuffer points;
  try {
    points = fromPointCloud2(msg, settings_.detector.preset.cloud);
  } catch (const CloudError& e) {
    reject(toString(e.code()), describeCloud(msg) + ": " + e.what());
    return;
  }
  const std::string size_problem = sizeProblem(points);
  if (!size_problem.empty()) {
    reject("wrong_size", describeCloud(msg) + ": " + size_problem);
    return;
  }
  // The scan is taken at the start of its sweep (deskew.h): its pose from tf there, and its
  // points moved there with the motion over the sweep when tf gives it.
  const DeskewConfig& deskew_config = settings_.detector.detector.deskew;
  // (Not before time 0: ros::Time cannot hold it, e.g. a cloud stamped 0 with azimuth times.)
  const double sweep_start =
      std::max(0.0, msg.header.stamp.toSec() + sweepReferenceOffset(points.view(), deskew_config));
  std::optional<Eigen::Isometry3d> pose =
      lookupPose(msg.header.frame_id, ros::Time(sweep_start), o.tf_timeout);
  std::optional<SweepMotion> motion;
  if (pose && deskew_config.enabled) {
    motion = sweepMotionAt(msg.header.frame_id, sweep_start, *pose);
  }
  DeskewedScan& deskewed = deskewed_;  // its arrays reused scan after scan
  deskew(points.view(), motion, deskew_config, deskewed);
  // A cloud without per-point times left as measured keeps its own stamp, and its pose there.
  const double reference = std::max(0.0, msg.header.stamp.toSec() + deskewed.reference_offset);
  if (pose && reference != sweep_start) {
    pose = lookupPose(msg.header.frame_id, ros::Time(reference), o.tf_timeout);
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++deskew_outcomes_[toString(deskewed.outcome)];
  }
  const double conversion_ms = msSince(start);  // conversion and deskewing

  // Sparse sensors: the keyframe's panorama from the local map of the last scans, registered by
  // their tf poses (without a pose: from this scan alone, counted as no_pose).
  Panorama map_panorama;
  double map_ms = 0.0;
  if (local_map_) {
    const Clock::time_point t = Clock::now();
    const LocalMapOutcome outcome = local_map_->add(deskewed.view, reference, pose);
    local_map_->render(map_panorama);
    map_ms = msSince(t);
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++local_map_outcomes_[toString(outcome)];
    local_map_scans_ = local_map_->scans();
    local_map_points_ = local_map_->points();
    local_map_bytes_ = local_map_->bytes();
  }

  DetectionResult result;
  std::vector<cv::Point2f> match_pixels;
  DetectorStatus status;
  {
    std::lock_guard<std::mutex> lock(detector_mutex_);
    if (detector_->frameId() != msg.header.frame_id) detector_->setFrameId(msg.header.frame_id);
    try {
      if (local_map_) {
        result = detector_->processPanorama(std::move(map_panorama), reference, pose);
        result.timings.projection_ms = map_ms;
        result.timings.total_ms += map_ms;
      } else {
        result = detector_->process(deskewed.view, reference, pose);
      }
    } catch (const ScanRejected& e) {
      // Nothing was stored. Other exceptions (index, memory) are errors, counted by the worker;
      // they leave store and index as they were, so the next scan goes on.
      reject("projection", describeCloud(msg) + ": " + e.what());
      return;
    }
    if (!result.loop_closures.empty() && publish_matches_) {
      match_pixels = detector_->keyframe(result.loop_closures.front().verified_match_id).pixels;
    }
    status = detector_->status();
  }

  if (result.inserted) {
    if (marker_keyframes_.size() <= result.keyframe_id) {
      marker_keyframes_.resize(result.keyframe_id + 1);
    }
    MarkerKeyframe& k = marker_keyframes_[result.keyframe_id];
    k.session = result.session;
    if (pose) k.position = pose->translation();
  }
  // Between keyframes: a closure of a scan that is not one is handed on to the last keyframe.
  for (const LoopClosure& c : result.loop_closures)
    loop_edges_.emplace_back(c.query_id, c.match_id);

  const double latency_ms = msSince(scan.arrival);
  // Stamped with the keyframe's time, the start of the sweep (the cloud's stamp for ouster_ros,
  // velodyne_pointcloud and ilc simulate): a backend takes the keyframe's pose there.
  std_msgs::Header keyframe_header = msg.header;
  keyframe_header.stamp = ros::Time(reference);
  closures_pub_.publish(toLoopClosureArrayMsg(result, keyframe_header, extractor_name_, index_name_,
                                              latency_ms, o.fixed_frame));

  if (publish_panorama_ && panorama_pub_.getNumSubscribers() > 0) {
    panorama_pub_.publish(
        cv_bridge::CvImage(msg.header, "mono8", result.panorama.intensity).toImageMsg());
  }
  if (publish_matches_) {
    if (!result.loop_closures.empty() && matches_pub_.getNumSubscribers() > 0) {
      publishMatches(result, msg.header, match_pixels);
    }
    if (result.inserted) panorama_cache_.put(result.keyframe_id, result.panorama.intensity);
  }
  if (publish_markers_ && pose) publishMarkers(msg.header.stamp, !result.loop_closures.empty());
  if (local_map_ && o.publish_local_map && local_map_pub_.getNumSubscribers() > 0) {
    publishLocalMap(keyframe_header);
  }

  std::lock_guard<std::mutex> lock(stats_mutex_);
  ++processed_;
  loop_closures_ += result.loop_closures.size();
  detector_status_ = status;
  const StageTimings& t = result.timings;
  const double values[kStageCount] = {conversion_ms, t.projection_ms,   t.extraction_ms,
                                      t.query_ms,    t.verification_ms, t.insertion_ms,
                                      t.total_ms,    latency_ms};
  for (std::size_t i = 0; i < kStageCount; ++i) timings_[i].add(values[i]);
}

void LoopClosureNodelet::Impl::publishLocalMap(const std_msgs::Header& header) {
  const sensor_msgs::PointCloud2 cloud = toXyziCloud(local_map_->cloud(), header);
#ifdef ILC_HAVE_PCL_ROS
  const std::string& fixed = settings_.options.fixed_frame;
  if (tf_buffer_ && tf_buffer_->canTransform(fixed, header.frame_id, header.stamp)) {
    sensor_msgs::PointCloud2 moved;
    if (pcl_ros::transformPointCloud(fixed, cloud, moved, *tf_buffer_)) {
      local_map_pub_.publish(moved);
      return;
    }
  }
#endif
  local_map_pub_.publish(cloud);
}

void LoopClosureNodelet::Impl::publishMatches(const DetectionResult& result,
                                              const std_msgs::Header& header,
                                              const std::vector<cv::Point2f>& match_pixels) {
  const LoopClosure& best = result.loop_closures.front();
  MatchImageInput in;
  in.query = result.panorama.intensity;
  in.query_pixels.reserve(result.features.keypoints.size());
  for (const Keypoint& k : result.features.keypoints) in.query_pixels.push_back(k.pixel);
  in.match = panorama_cache_.get(best.verified_match_id);
  if (!in.match.empty() && in.match.cols != in.query.cols) in.match = cv::Mat();
  in.match_pixels = match_pixels;
  in.pairs = best.inlier_pairs;
  std::ostringstream caption;
  caption.precision(3);
  caption << "query " << best.query_id << " (session " << best.query_session << ")  <->  match "
          << best.verified_match_id << " (session " << best.match_session << ")   score "
          << best.score << "   inliers " << best.inliers << "/" << best.matches;
  if (best.retargeted) caption << "   closure to " << best.match_id;
  in.caption = caption.str();
  matches_pub_.publish(cv_bridge::CvImage(header, "bgr8", drawLoopMatches(in)).toImageMsg());
}

void LoopClosureNodelet::Impl::publishMarkers(const ros::Time& stamp, bool force) {
  if (markers_pub_.getNumSubscribers() == 0) return;
  const Clock::time_point now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_markers_).count();
  if (!force && since < settings_.options.marker_period) return;
  last_markers_ = now;
  markers_pub_.publish(
      buildLoopMarkers(marker_keyframes_, loop_edges_, settings_.options.fixed_frame, stamp));
}

bool LoopClosureNodelet::Impl::onSave(intensity_loop_closure::SaveDatabase::Request&,
                                      intensity_loop_closure::SaveDatabase::Response& res) {
  const LoopDetectorConfig& dc = settings_.detector.detector;
  res.database_dir = dc.database_dir;
  try {
    std::lock_guard<std::mutex> lock(detector_mutex_);
    if (dc.database_dir.empty()) {
      res.success = false;
      res.message = "the database is in memory (database_dir is \"\"): nothing to save";
    } else if (dc.read_only) {
      res.success = false;
      res.message = "the database is read-only: nothing to save";
    } else {
      detector_->saveSnapshot();
      res.success = true;
      res.message = "index snapshot written to " + dc.database_dir;
    }
    const DetectorStatus s = detector_->status();
    res.keyframes = s.keyframes;
    res.snapshot_keyframes = s.snapshot_keyframes;
  } catch (const std::exception& e) {
    res.success = false;
    res.message = std::string("saving failed: ") + e.what();
  }
  if (res.success) {
    NODELET_INFO("save_database: %s (%lu keyframes)", res.message.c_str(),
                 static_cast<unsigned long>(res.keyframes));
  } else {
    NODELET_WARN("save_database: %s", res.message.c_str());
  }
  return true;
}

bool LoopClosureNodelet::Impl::onReset(intensity_loop_closure::ResetSession::Request&,
                                       intensity_loop_closure::ResetSession::Response& res) {
  try {
    std::lock_guard<std::mutex> lock(detector_mutex_);
    res.previous_session = detector_->session();
    res.session = detector_->startSession();
    res.success = true;
    res.message = "session " + std::to_string(res.previous_session) + " ended, session " +
                  std::to_string(res.session) + " started";
    const DetectorStatus s = detector_->status();
    std::lock_guard<std::mutex> stats_lock(stats_mutex_);
    detector_status_ = s;
  } catch (const std::exception& e) {
    res.success = false;
    res.message = std::string("starting a session failed: ") + e.what();
  }
  NODELET_INFO("reset_session: %s", res.message.c_str());
  return true;
}

bool LoopClosureNodelet::Impl::onStatus(intensity_loop_closure::GetStatus::Request&,
                                        intensity_loop_closure::GetStatus::Response& res) {
  const LoopDetectorConfig& dc = settings_.detector.detector;
  res.received = received_.load();
  res.skipped = queue_.dropped();
  res.queued = static_cast<uint32_t>(queue_.size());
  res.database_dir = dc.database_dir;
  res.extractor = extractor_name_;
  res.index = index_name_;
  std::lock_guard<std::mutex> lock(stats_mutex_);
  res.processed = processed_;
  res.rejected = rejected_;
  for (const auto& [cause, count] : rejected_by_cause_) {
    res.rejected_causes.push_back(cause);
    res.rejected_counts.push_back(count);
  }
  res.last_rejection = last_rejection_;
  for (const auto& [outcome, count] : deskew_outcomes_) {
    res.deskew_outcomes.push_back(outcome);
    res.deskew_counts.push_back(count);
  }
  for (const auto& [outcome, count] : local_map_outcomes_) {
    res.local_map_outcomes.push_back(outcome);
    res.local_map_counts.push_back(count);
  }
  res.local_map_scans = static_cast<uint32_t>(local_map_scans_);
  res.local_map_points = local_map_points_;
  res.local_map_bytes = local_map_bytes_;
  res.errors = errors_;
  res.keyframes = detector_status_.keyframes;
  res.loop_closures = loop_closures_;
  res.session = detector_status_.session;
  res.index_entries = detector_status_.index_entries;
  res.snapshot_keyframes = detector_status_.snapshot_keyframes;
  res.unpersisted_keyframes = detector_status_.unpersisted_keyframes;
  res.dropped_keyframes = detector_status_.dropped_keyframes;
  res.non_keyframes = detector_status_.non_keyframes;
  res.keyframes_promoted = detector_status_.keyframes_promoted;
  res.closures_handed_on = detector_status_.closures_handed_on;
  res.closures_retargeted = detector_status_.closures_retargeted;
  res.closures_suppressed = detector_status_.closures_suppressed;
  res.persist_failures = detector_status_.persist_failures;
  res.last_persist_error = detector_status_.last_persist_error;
  res.timing_samples = static_cast<uint32_t>(timings_.front().size());
  for (std::size_t i = 0; i < kStageCount; ++i) {
    intensity_loop_closure::StageTiming t;
    t.stage = kStages[i];
    t.median_ms = timings_[i].median();
    t.p95_ms = timings_[i].percentile(0.95);
    t.max_ms = timings_[i].max();
    res.timings.push_back(t);
  }
  return true;
}

bool LoopClosureNodelet::Impl::onKeyframe(intensity_loop_closure::GetKeyframe::Request& req,
                                          intensity_loop_closure::GetKeyframe::Response& res) {
  std::lock_guard<std::mutex> lock(detector_mutex_);
  res.keyframes = detector_->size();
  if (req.id >= detector_->size()) {
    res.found = false;
    res.message = "no keyframe " + std::to_string(req.id) + ": the database has " +
                  std::to_string(detector_->size()) + " keyframes";
    return true;
  }
  const StoredKeyframe& k = detector_->keyframe(req.id);
  res.found = true;
  res.session = k.session;
  res.stamp = ros::Time(std::max(0.0, k.stamp));
  res.frame_id = k.frame_id;
  res.pose_frame_id = settings_.options.fixed_frame;
  res.pose_valid = k.pose.has_value();
  if (k.pose) res.pose = toPoseMsg(*k.pose);
  res.message = res.pose_valid ? "" : "the keyframe was recorded without a pose";
  return true;
}

#ifdef ILC_HAVE_DYNAMIC_RECONFIGURE
void LoopClosureNodelet::Impl::startReconfigure(ros::NodeHandle private_nh, ros::NodeHandle mt_nh) {
  // Its own namespace: the server writes its values as parameters there, which the nodelet does
  // not read at start-up (nodeletSettingsFromYaml skips "reconfigure"). Its service on the
  // multi-threaded queue, as the others.
  ros::NodeHandle nh(private_nh.getNamespace() + "/" + kReconfigureNamespace);
  nh.setCallbackQueue(mt_nh.getCallbackQueue());
  reconfigure_ =
      std::make_unique<dynamic_reconfigure::Server<intensity_loop_closure::ThresholdsConfig>>(
          reconfigure_mutex_, nh);
  // The values in use, not the .cfg file's defaults nor those left on the parameter server by a
  // previous run.
  intensity_loop_closure::ThresholdsConfig current;
  putThresholds(detector_->thresholds(), current);
  current.publish_panorama = publish_panorama_;
  current.publish_matches = publish_matches_;
  current.publish_markers = publish_markers_;
  reconfigure_->updateConfig(current);
  reconfigure_->setCallback([this](intensity_loop_closure::ThresholdsConfig& config, uint32_t) {
    onReconfigure(config);
  });
}

void LoopClosureNodelet::Impl::onReconfigure(intensity_loop_closure::ThresholdsConfig& config) {
  const RuntimeThresholds t = thresholdsOf(config);
  {
    std::lock_guard<std::mutex> lock(detector_mutex_);
    const RuntimeThresholds before = detector_->thresholds();
    try {
      detector_->setThresholds(t);
      if (!(t == before)) {
        NODELET_INFO(
            "reconfigure: min_score %.3f, top_k %d, min_inliers %d, bev_min_accept_inliers %d, "
            "max_closures_per_scan %d from the next scan",
            t.min_score, t.top_k, t.min_inliers, t.bev_min_accept_inliers, t.max_closures_per_scan);
      }
    } catch (const std::invalid_argument& e) {
      NODELET_WARN("reconfigure: refused (%s); the thresholds stay as they were", e.what());
      putThresholds(before, config);
    }
  }
  publish_panorama_ = config.publish_panorama;
  publish_matches_ = config.publish_matches;
  publish_markers_ = config.publish_markers;
}
#endif

LoopClosureNodelet::LoopClosureNodelet() = default;
LoopClosureNodelet::~LoopClosureNodelet() = default;

void LoopClosureNodelet::onInit() {
  try {
    impl_ = std::make_unique<Impl>(getName(), getNodeHandle(), getMTNodeHandle(),
                                   getPrivateNodeHandle());
  } catch (const std::exception& e) {
    NODELET_FATAL("%s cannot start: %s", getName().c_str(), e.what());
    // Loading fails: the manager reports it and keeps running; the standalone node exits.
    throw;
  }
}

}  // namespace ilc

PLUGINLIB_EXPORT_CLASS(ilc::LoopClosureNodelet, nodelet::Nodelet)
