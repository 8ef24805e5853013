// The corridor benchmark set (cpp_tests/bench/corridor.hpp), built on demand into the build
// directory: every octobatch method on 1, 2 and 3 threads gives OctoMap's computeUpdate key sets
// on a spread of its scans, at two resolutions, with and without maxrange.
#include "common.hpp"

#include "bench/corridor.hpp"

#include <cstdio>

int main() {
  if (!test::haveData({"scan.dat.bz2", "geb079.bt"})) return test::result();
  test::Stopwatch clock;
  std::unique_ptr<octomap::ScanGraph> graph;
  {
    test::QuietCerr quiet;
    graph = corridor::load(OCTOBATCH_CORRIDOR_GRAPH, test::dataPath("geb079.bt"), test::dataPath("scan.dat.bz2"));
  }
  CHECK(graph->size() == corridor::kScans);
  const std::vector<test::Variant> variants = test::allVariants();
  long batches = 0, scans = 0;
  for (size_t i = 0; i < graph->size(); i += 13) {
    if (!test::sampled(i / 13)) continue;
    const octomap::ScanNode* node = *(graph->begin() + static_cast<long>(i));
    CHECK(node->pose.trans() == corridor::sensorOrigin(static_cast<int>(i)));
    const octomap::Pointcloud cloud = test::transformed(*node->scan, node->pose);
    ++scans;
    for (double res : {0.1, 0.2}) {
      for (double maxrange : {-1.0, 6.0}) {
        octomap::OcTree tree(res);
        octomap::KeySet free_cells, occupied_cells;
        tree.computeUpdate(cloud, node->pose.trans(), free_cells, occupied_cells, maxrange);
        const test::SortedKeys sorted_free(free_cells), sorted_occupied(occupied_cells);
        for (const test::Variant& v : variants) {
          octobatch::Updater updater(res, v.options);
          const octobatch::Batch b = updater.computeUpdate(cloud, node->pose.trans(), maxrange);
          const std::string what = test::str("[", v.name, "] corridor scan ", i, " res ", res, " maxrange ", maxrange);
          test::compareKeySet(what + " free", b.free(), sorted_free);
          test::compareKeySet(what + " occupied", b.occupied(), sorted_occupied);
          ++batches;
        }
      }
    }
  }
  std::printf("corridor: %ld scans x 2 resolutions x 2 maxranges x %zu variants = %ld batches equal to OctoMap's, "
              "%ld failures, %.1f s\n",
              scans, variants.size(), batches, test::failureCount(), clock.seconds());
  return test::result();
}
