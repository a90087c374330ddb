#include "rostest_support.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <gtest/gtest.h>
#include <ros/master.h>

namespace ilc {
namespace test {

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const std::string& log_file)
    : log_file_(log_file) {
  if (argv.empty()) throw std::invalid_argument("ChildProcess: no program");
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    const int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      ::close(fd);
    }
    // A process group of its own: a signal reaches what it starts (xvfb-run, rviz) too.
    ::setpgid(0, 0);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execvp(args[0], args.data());
    std::perror("execvp");
    ::_exit(127);
  }
  ::setpgid(pid_, pid_);  // also here: whichever runs first
}

ChildProcess::~ChildProcess() {
  if (!exited_) stop();
}

bool ChildProcess::wait(double timeout_s) {
  if (exited_) return true;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  do {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      exited_ = true;
      exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < end);
  return false;
}

void ChildProcess::stop(int signal_number, double timeout_s) {
  if (exited_) return;
  ::kill(-pid_, signal_number);
  if (!wait(timeout_s)) {
    ::kill(-pid_, SIGKILL);
    wait(5.0);
  }
}

bool ChildProcess::running() { return !wait(0.0); }

std::string ChildProcess::output() const {
  std::ifstream in(log_file_);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int runCommand(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buf{};
  std::string out;
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  const int status = ::pclose(pipe);
  if (output != nullptr) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool onPath(const std::string& program) {
  return runCommand("command -v '" + program + "' >/dev/null") == 0;
}

std::vector<std::string> subscribersOf(const std::string& topic) {
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  std::vector<std::string> nodes;
  if (!ros::master::execute("getSystemState", request, response, payload, false)) return nodes;
  // payload: [publishers, subscribers, services], each [[topic, [nodes...]], ...]
  XmlRpc::XmlRpcValue& subscribers = payload[1];
  for (int i = 0; i < subscribers.size(); ++i) {
    if (static_cast<std::string>(subscribers[i][0]) != topic) continue;
    for (int j = 0; j < subscribers[i][1].size(); ++j) {
      nodes.push_back(static_cast<std::string>(subscribers[i][1][j]));
    }
  }
  return nodes;
}

bool waitForSubscriber(const std::string& topic, const std::string& node_part, double timeout_s) {
  return spinUntil(
      [&] {
        for (const auto& n : subscribersOf(topic)) {
          if (n.find(node_part) != std::string::npos) return true;
        }
        return false;
      },
      timeout_s);
}

bool playBag(const std::string& bag, const std::vector<std::string>& remaps,
             const std::string& extra_options) {
  // Options that take lists (--topics) last: they consume the arguments after them.
  std::string cmd = "rosbag play -q -d 1 '" + bag + "'";
  for (const auto& r : remaps) cmd += " " + r;
  cmd += " " + extra_options;
  std::string out;
  const int status = runCommand(cmd, &out);
  if (status != 0) ROS_ERROR("%s failed (%d): %s", cmd.c_str(), status, out.c_str());
  return status == 0;
}

bool spinUntil(const std::function<bool()>& done, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (ros::ok() && std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    ros::spinOnce();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

std::string makeTempDir(const std::string& name) {
  std::string pattern = ::testing::TempDir() + "/ilc_" + name + "_XXXXXX";
  char* made = ::mkdtemp(pattern.data());
  if (made == nullptr) throw std::runtime_error("mkdtemp failed for " + pattern);
  return pattern;
}

ScopedTempDir::~ScopedTempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string develBinDir() { return ILC_DEVEL_BIN_DIR; }

}  // namespace test
}  // namespace ilc
