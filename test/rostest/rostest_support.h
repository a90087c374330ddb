#pragma once
/// @file rostest_support.h
/// @brief What the rostests of the nodelet share: child processes (rosbag play, nodes), waiting
/// for subscriptions on the master, collecting messages, calling services with a timeout.

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <ros/ros.h>

namespace ilc {
namespace test {

/// @brief A child process with its output (stdout and stderr) in a file; SIGINT on destruction.
class ChildProcess {
 public:
  /// @brief Starts @p argv (argv[0] is looked up on PATH) with its output in @p log_file.
  ChildProcess(const std::vector<std::string>& argv, const std::string& log_file);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// @brief Waits up to @p timeout_s for the exit; returns true when it exited.
  bool wait(double timeout_s);
  /// @brief Sends @p signal (SIGINT by default) and waits up to @p timeout_s, then SIGKILL.
  void stop(int signal_number = 2, double timeout_s = 20.0);
  bool running();
  /// @brief Exit code (-1 while running or when killed by a signal).
  int exitCode() const { return exit_code_; }
  std::string output() const;

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  bool exited_ = false;
  std::string log_file_;
};

/// @brief Runs a shell command to completion; returns its exit status, output in @p output.
int runCommand(const std::string& command, std::string* output = nullptr);

/// @brief True when @p program is an executable on PATH.
bool onPath(const std::string& program);

/// @brief Names of the nodes subscribed to @p topic according to the master.
std::vector<std::string> subscribersOf(const std::string& topic);
/// @brief Waits (spinning) until a node whose name contains @p node_part subscribes to
/// @p topic ("" = any node).
bool waitForSubscriber(const std::string& topic, const std::string& node_part, double timeout_s);

/// @brief `rosbag play -q -d 1 BAG [remaps...] EXTRA_OPTIONS` to completion (-d 1: a second
/// after advertising, for subscribers to connect); true on exit status 0.
bool playBag(const std::string& bag, const std::vector<std::string>& remaps,
             const std::string& extra_options = "");

/// @brief Spins until @p done() or @p timeout_s; returns done().
bool spinUntil(const std::function<bool()>& done, double timeout_s);

/// @brief Calls service @p name (waiting up to @p timeout_s for it to appear).
template <typename Service>
bool callService(const std::string& name, Service& srv, double timeout_s = 10.0) {
  if (!ros::service::waitForService(name, ros::Duration(timeout_s))) return false;
  return ros::service::call(name, srv);
}

/// @brief Messages received on one topic, kept in order (thread-safe).
template <typename Msg>
class Collector {
 public:
  Collector(ros::NodeHandle& nh, const std::string& topic, uint32_t queue = 1000)
      : sub_(nh.subscribe(topic, queue, &Collector::onMessage, this)) {}
  std::vector<typename Msg::ConstPtr> messages() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_.size();
  }
  const ros::Subscriber& subscriber() const { return sub_; }

 private:
  void onMessage(const typename Msg::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    messages_.push_back(msg);
  }
  mutable std::mutex mutex_;
  std::vector<typename Msg::ConstPtr> messages_;
  ros::Subscriber sub_;
};

/// @brief A fresh temporary directory for one test.
std::string makeTempDir(const std::string& name);

/// @brief makeTempDir() removed again when the test ends, failed or not (the bags are large;
/// what a failure needs, the tests print).
class ScopedTempDir {
 public:
  explicit ScopedTempDir(const std::string& name) : path_(makeTempDir(name)) {}
  ~ScopedTempDir();
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// @brief The package's devel binary folder (the node and tools).
std::string develBinDir();

}  // namespace test
}  // namespace ilc
