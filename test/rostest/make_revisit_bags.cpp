// Writes the revisit bags of the rostests (revisit_bags.h) into a folder, for the latency
// measurement (scripts/measure_latency.sh) and for trying the launch files by hand.
//   make_revisit_bags DIR
#include <cstdio>
#include <filesystem>

#include "revisit_bags.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_revisit_bags DIR\n");
    return 2;
  }
  std::filesystem::create_directories(argv[1]);
  const ilc::test::RevisitBags bags = ilc::test::writeRevisitBags(argv[1]);
  std::printf("%s (%zu scans)\n%s (%zu scans)\ntopic %s, frame %s, tf %s -> %s\n",
              bags.first.path.c_str(), bags.first.stamps.size(), bags.second.path.c_str(),
              bags.second.stamps.size(), bags.topic.c_str(), bags.frame_id.c_str(),
              bags.odom_frame.c_str(), bags.frame_id.c_str());
  return 0;
}
