/// `ilc db info DIR` and `ilc db verify DIR`: what a loop-closure database holds, and whether
/// it is consistent (SQLite integrity, keyframe checksums, id continuity, index snapshot against
/// a rebuild from the keyframes). `ilc db export DIR --tum F --csv F`: the keyframes' stamps,
/// frames and poses, for a backend or a session that localises against a saved map.
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "intensity_loop_closure/common/binary_io.h"
#include "intensity_loop_closure/detector/loop_detector.h"
#include "intensity_loop_closure/sim/sim_output.h"

namespace ilc {
namespace tools {
namespace {

struct DbOptions {
  std::string dir;
  std::string vocabulary;
  bool json = false;
};

/// Prints the report; returns the number of problems.
std::size_t printReport(const DatabaseReport& r, bool verified, bool json) {
  if (json) {
    nlohmann::json j;
    j["directory"] = r.directory;
    j["shape"] = r.shape;
    j["keyframes"] = r.keyframes;
    nlohmann::json sessions = nlohmann::json::array();
    for (const SessionSummary& s : r.sessions) {
      sessions.push_back({{"id", s.id},
                          {"keyframes", s.keyframes},
                          {"first_id", s.first_id},
                          {"first_stamp", s.first_stamp},
                          {"last_stamp", s.last_stamp}});
    }
    j["sessions"] = sessions;
    j["database_bytes"] = r.database_bytes;
    j["snapshot_present"] = r.snapshot_present;
    j["snapshot_bytes"] = r.snapshot_bytes;
    j["snapshot_keyframes"] = r.snapshot_keyframes;
    j["index"] = r.index;
    if (verified) {
      j["descriptors"] = r.descriptors;
      j["index_checked"] = r.index_checked;
      j["problems"] = r.problems;
      j["ok"] = r.problems.empty();
    }
    std::cout << j.dump(2) << "\n";
    return r.problems.size();
  }
  std::cout << "database " << r.directory << "\n";
  for (const auto& kv : r.shape) std::cout << "  " << kv.first << ": " << kv.second << "\n";
  std::cout << "  keyframes: " << r.keyframes << " in " << r.sessions.size() << " session(s), "
            << r.database_bytes / 1024 << " KiB\n";
  for (const SessionSummary& s : r.sessions) {
    std::cout << "    session " << s.id << ": " << s.keyframes << " keyframes";
    if (s.keyframes > 0) {
      std::cout << " from id " << s.first_id << ", stamps " << std::fixed << s.first_stamp << " .. "
                << s.last_stamp << std::defaultfloat;
    }
    std::cout << "\n";
  }
  std::cout << "  index snapshot: "
            << (r.snapshot_present ? std::to_string(r.snapshot_keyframes) + " keyframes, " +
                                         std::to_string(r.snapshot_bytes / 1024) + " KiB"
                                   : std::string("none"))
            << "\n  index: " << r.index << "\n";
  if (verified) {
    std::cout << "  descriptors: " << r.descriptors
              << "\n  index checked against a rebuild: " << (r.index_checked ? "yes" : "no")
              << "\n";
    for (const std::string& p : r.problems) std::cout << "  PROBLEM: " << p << "\n";
    std::cout << (r.problems.empty() ? "ok" : std::to_string(r.problems.size()) + " problem(s)")
              << "\n";
  }
  return r.problems.size();
}

void addDbSubcommand(CLI::App* db, const std::string& name, const std::string& help, bool verify) {
  auto o = std::make_shared<DbOptions>();
  CLI::App* cmd = db->add_subcommand(name, help);
  cmd->add_option("dir", o->dir, "Database directory")->required();
  cmd->add_option("--vocabulary", o->vocabulary,
                  "BoW databases: the vocabulary, to read and check the index");
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o, verify]() {
    const std::size_t problems =
        printReport(inspectDatabase(o->dir, verify, o->vocabulary), verify, o->json);
    if (problems > 0) throw CLI::RuntimeError(2);
  });
}

struct ExportOptions {
  std::string dir;
  std::string tum;
  std::string csv;
  uint32_t session = 0;
};

/// What `ilc db export` wrote.
struct ExportCounts {
  std::size_t keyframes = 0;  ///< of the selected session(s)
  std::size_t with_pose = 0;  ///< of those, with a pose (the TUM file's lines)
  std::size_t skipped = 0;    ///< of other sessions
};

ExportCounts exportKeyframes(const ExportOptions& o) {
  const KeyframeStore store(o.dir, StoreShape{}, KeyframeStore::Mode::kReadOnly);
  if (o.session > 0) {
    bool known = false;
    for (const SessionSummary& s : store.sessions()) known = known || s.id == o.session;
    if (!known) {
      throw std::invalid_argument("database '" + o.dir + "' has no session " +
                                  std::to_string(o.session));
    }
  }
  ExportCounts counts;
  std::vector<double> stamps;
  std::vector<Eigen::Isometry3d> poses;
  std::ostringstream csv;
  csv << "id,session,stamp,frame_id,pose_valid,x,y,z,qx,qy,qz,qw\n" << std::setprecision(9);
  store.forEach(0, [&](const Keyframe& k) {
    if (o.session > 0 && k.session != o.session) {
      ++counts.skipped;
      return;
    }
    ++counts.keyframes;
    csv << k.id << ',' << k.session << ',' << std::fixed << std::setprecision(6) << k.stamp
        << std::defaultfloat << std::setprecision(9) << ',' << k.frame_id << ','
        << (k.pose ? 1 : 0);
    if (k.pose) {
      ++counts.with_pose;
      stamps.push_back(k.stamp);
      poses.push_back(*k.pose);
      const Eigen::Vector3d t = k.pose->translation();
      const Eigen::Quaterniond q(k.pose->linear());
      csv << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << q.x() << ',' << q.y() << ','
          << q.z() << ',' << q.w() << '\n';
    } else {
      csv << ",,,,,,,\n";
    }
  });
  if (!o.tum.empty()) writeTumPoses(o.tum, stamps, poses);
  if (!o.csv.empty()) {
    const std::string text = csv.str();
    writeFileAtomic(o.csv, std::vector<uint8_t>(text.begin(), text.end()));
  }
  return counts;
}

void addExportSubcommand(CLI::App* db) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* cmd = db->add_subcommand(
      "export",
      "Write the keyframes' stamps and poses: a TUM trajectory (keyframes with a pose) and a CSV "
      "of every keyframe (id, session, stamp, frame, pose)");
  cmd->add_option("dir", o->dir, "Database directory")->required();
  cmd->add_option("--tum", o->tum, "TUM file: 'stamp x y z qx qy qz qw' per keyframe with a pose");
  cmd->add_option("--csv", o->csv,
                  "CSV file: id,session,stamp,frame_id,pose_valid,x,y,z,qx,qy,qz,qw per keyframe");
  cmd->add_option("--session", o->session, "Only this session's keyframes (1-based)")
      ->check(CLI::PositiveNumber);
  cmd->callback([o]() {
    if (o->tum.empty() && o->csv.empty()) {
      throw CLI::ValidationError("--tum / --csv", "give at least one output file");
    }
    const ExportCounts c = exportKeyframes(*o);
    std::cout << "exported " << c.keyframes << " keyframes (" << c.with_pose << " with a pose"
              << (c.skipped > 0 ? ", " + std::to_string(c.skipped) + " of other sessions left out"
                                : std::string())
              << ")";
    if (!o->tum.empty()) std::cout << " to " << o->tum;
    if (!o->csv.empty()) std::cout << (o->tum.empty() ? " to " : " and ") << o->csv;
    std::cout << "\n";
  });
}

}  // namespace

void addDbCommand(CLI::App& app) {
  CLI::App* db = app.add_subcommand("db", "Inspect a loop-closure database directory");
  db->require_subcommand(1);
  addDbSubcommand(db, "info", "Shape, sessions, counts and index snapshot of a database", false);
  addDbSubcommand(db, "verify",
                  "Integrity check: SQLite, keyframe checksums, ids, index snapshot vs rebuild "
                  "(exit status 2 when a problem is found)",
                  true);
  addExportSubcommand(db);
}

}  // namespace tools
}  // namespace ilc
