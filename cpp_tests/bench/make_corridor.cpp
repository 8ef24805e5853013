// Writes the corridor benchmark set (see corridor.hpp) as an OctoMap ScanGraph.
// Usage: make_corridor [output.graph] [geb079.bt] [scan.dat.bz2]
#include "corridor.hpp"

#include <cstdio>
#include <iostream>

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "corridor.graph";
  const std::string map = argc > 2 ? argv[2] : OCTOMAP_DATA_DIR "/geb079.bt";
  const std::string scan = argc > 3 ? argv[3] : OCTOMAP_DATA_DIR "/scan.dat.bz2";
  try {
    std::remove(out.c_str());
    auto graph = corridor::load(out, map, scan);
    size_t points = 0;
    for (auto* node : *graph) points += node->scan->size();
    std::cout << "wrote " << out << ": " << graph->size() << " scans, " << points / graph->size()
              << " points per scan on average\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "make_corridor: " << e.what() << "\n";
    return 1;
  }
}
