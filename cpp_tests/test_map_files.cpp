// octobatch::Map files both ways with liboctomap, and hostile files.
//
// Both ways: what OctoMap writes (.bt by writeBinary and writeBinaryConst, .ot by write; to files,
// streams and memory; Debian's geb079.bt; empty trees) reads into a Map equal to the OcTree that
// OctoMap reads from it, and what the Map writes reads into an OcTree equal to the Map; the bytes
// are equal to OctoMap's for the same tree; toOcTree/fromOcTree keep nodes and parameters.
//
// Hostile files: every truncation of a small .bt and .ot, thousands of seeded random bit flips
// and byte garbage, and headers with absurd sizes, resolutions and ids all give OB_FORMAT (the
// message naming the byte offset where it applies) and leave the map unchanged, or read into a
// consistent map; never a crash (this test also runs under AddressSanitizer). And the C ABI's
// status codes for bad arguments, missing files and unwritable paths.
#include "map_common.hpp"

#include <octomap/OcTree.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace {

using maptest::point3d;

std::string tempPath(const std::string& name) { return std::string("test_map_files_") + name; }

std::string slurp(const std::string& path) {
  std::ifstream f(path.c_str(), std::ios_base::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// The status of a failing call, OB_OK when it does not throw.
template <class F>
ob_status statusOf(F&& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const octobatch::Error& e) {
    if (message) *message = e.what();
    return e.status();
  }
  return OB_OK;
}

/// A tree with free, occupied and pruned parts: a sphere scan at 0.2 m.
std::unique_ptr<octomap::OcTree> sampleTree(double res) {
  std::unique_ptr<octomap::OcTree> t(new octomap::OcTree(res));
  const point3d origin(0.01f, 0.01f, 0.02f);
  maptest::QuietStderr quiet;
  t->insertPointCloud(maptest::sphereCloud(origin), origin);
  return t;
}

void octomapToMap(octomap::OcTree& source, const std::string& what) {
  // .bt through a file, writeBinaryConst and writeBinary.
  const std::string bt = tempPath("a.bt");
  {
    maptest::QuietStderr quiet;
    CHECK(source.writeBinaryConst(bt));
  }
  octomap::OcTree expected(0.1);
  {
    maptest::QuietStderr quiet;
    CHECK(expected.readBinary(bt));
  }
  octobatch::Map m(0.5);
  m.readBinary(bt);
  maptest::compareMap(what + ": .bt (writeBinaryConst) read from a file", expected, m);
  {
    // OctoMap's OcTree(filename) against Map(filename): the file's resolution, not 0.1.
    maptest::QuietStderr quiet;
    octomap::OcTree named(bt);
    maptest::compareMap(what + ": Map(filename) of the .bt", named, octobatch::Map(bt));
  }
  std::ifstream in(bt.c_str(), std::ios_base::binary);
  octobatch::Map ms(0.5);
  ms.readBinary(in);
  maptest::compareMap(what + ": .bt read from a stream", expected, ms);

  octomap::OcTree copy(source);
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  {
    maptest::QuietStderr quiet;
    copy.writeBinary(s);
  }
  const std::string b = s.str();
  octobatch::Map mb(0.5);
  mb.readBinaryBuffer(b.data(), b.size());
  octomap::OcTree eb(0.1);
  std::istringstream is(b, std::ios_base::in | std::ios_base::binary);
  {
    maptest::QuietStderr quiet;
    eb.readBinary(is);
  }
  maptest::compareMap(what + ": .bt (writeBinary) read from memory", eb, mb);

  // .ot through a file and memory.
  const std::string ot = tempPath("a.ot");
  CHECK(source.write(ot));
  octobatch::Map mo = octobatch::Map::read(ot);
  maptest::compareMap(what + ": .ot read from a file", source, mo);
  const std::string o = maptest::otBytes(source);
  octobatch::Map mm = octobatch::Map::readBuffer(o.data(), o.size());
  maptest::compareMap(what + ": .ot read from memory", source, mm);
  std::istringstream os(o, std::ios_base::in | std::ios_base::binary);
  octobatch::Map mst = octobatch::Map::read(os);
  maptest::compareMap(what + ": .ot read from a stream", source, mst);
  std::remove(bt.c_str());
  std::remove(ot.c_str());
}

void mapToOctomap(octobatch::Map& m, const std::string& what) {
  const std::string bt = tempPath("b.bt"), ot = tempPath("b.ot");
  CHECK(m.writeBinaryConst(bt));
  octomap::OcTree a(0.1);
  {
    maptest::QuietStderr quiet;
    CHECK(a.readBinary(bt));
  }
  octobatch::Map back(0.1);
  back.readBinary(bt);
  maptest::compareMap(what + ": Map's .bt read by OctoMap", a, back);

  CHECK(m.write(ot));
  octomap::AbstractOcTree* r = nullptr;
  {
    maptest::QuietStderr quiet;
    r = octomap::AbstractOcTree::read(ot);
  }
  octomap::OcTree* t = dynamic_cast<octomap::OcTree*>(r);
  CHECK_MSG(t, what, ": OctoMap cannot read the Map's .ot");
  if (t) maptest::compareMap(what + ": Map's .ot read by OctoMap", *t, m);
  delete r;

  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  m.write(s);
  CHECK_MSG(s.str() == slurp(ot), what, ": write(ostream) and write(filename) differ");

  std::unique_ptr<octomap::OcTree> conv;
  {
    maptest::QuietStderr printed;
    conv = m.toOcTree();
    const std::string text = printed.text();
    CHECK_MSG(text.empty(), what, ": toOcTree printed to stderr: ", text);
  }
  maptest::compareMap(what + ": toOcTree", *conv, m);
  CHECK(conv->getProbHitLog() == m.getProbHitLog() && conv->getProbMissLog() == m.getProbMissLog() &&
        conv->getClampingThresMinLog() == m.getClampingThresMinLog() &&
        conv->getClampingThresMaxLog() == m.getClampingThresMaxLog() &&
        conv->getOccupancyThresLog() == m.getOccupancyThresLog());
  octobatch::Map again = octobatch::Map::fromOcTree(*conv);
  maptest::compareMap(what + ": fromOcTree(toOcTree)", *conv, again);
  CHECK(again.getProbHitLog() == m.getProbHitLog() && again.getClampingThresMaxLog() == m.getClampingThresMaxLog());

  // writeBinary changes the map as in OctoMap.
  octomap::OcTree ml(*conv);
  std::ostringstream so(std::ios_base::out | std::ios_base::binary);
  {
    maptest::QuietStderr quiet;
    ml.writeBinary(so);
  }
  CHECK(m.writeBinary(bt));
  CHECK_MSG(slurp(bt) == so.str(), what, ": writeBinary bytes differ from OctoMap's");
  maptest::compareMap(what + ": after writeBinary", ml, m);
  std::remove(bt.c_str());
  std::remove(ot.c_str());
}

long g_hostile = 0;

/// Reads hostile .bt bytes into a map: OB_FORMAT and no change, or a consistent map.
void hostileBt(const std::string& what, const std::string& bytes, octobatch::Map& m) {
  ++g_hostile;
  const std::string before = m.writeToBuffer().str();
  std::string msg;
  const ob_status s = statusOf([&] { m.readBinaryBuffer(bytes.data(), bytes.size()); }, &msg);
  if (s == OB_OK) {
    const std::string ot = m.writeToBuffer().str();
    octobatch::Map back = octobatch::Map::readBuffer(ot.data(), ot.size());
    CHECK_MSG(back.writeToBuffer().str() == ot && back.size() == m.size(), what, ": inconsistent map read");
    m.clear();
  } else {
    CHECK_MSG(s == OB_FORMAT, what, ": status ", ob_status_str(s), " ", msg);
    CHECK_MSG(m.writeToBuffer().str() == before, what, ": map changed by a failed read");
  }
}

/// Reads hostile .ot bytes: OB_FORMAT, or a consistent map.
void hostileOt(const std::string& what, const std::string& bytes) {
  ++g_hostile;
  std::string msg;
  const ob_status s = statusOf(
      [&] {
        octobatch::Map m = octobatch::Map::readBuffer(bytes.data(), bytes.size());
        const std::string ot = m.writeToBuffer().str();
        octobatch::Map back = octobatch::Map::readBuffer(ot.data(), ot.size());
        CHECK_MSG(back.writeToBuffer().str() == ot, what, ": inconsistent map read");
      },
      &msg);
  CHECK_MSG(s == OB_OK || s == OB_FORMAT, what, ": status ", ob_status_str(s), " ", msg);
}

void hostile() {
  std::unique_ptr<octomap::OcTree> small(new octomap::OcTree(0.5));
  {
    maptest::QuietStderr quiet;
    const point3d origin(0.1f, 0.2f, 0.3f);
    octomap::Pointcloud c = test::subsample(maptest::sphereCloud(origin), 97);
    small->insertPointCloud(c, origin);
  }
  const std::string bt = maptest::btBytes(*small), ot = maptest::otBytes(*small);
  std::printf("  hostile inputs from a %zu-node tree: .bt %zu bytes, .ot %zu bytes\n", small->size(), bt.size(),
              ot.size());
  octobatch::Map m(0.3);
  m.updateNode(octobatch::Key{{1, 2, 3}}, true);
  // Every truncation: a format error naming the offset, the map unchanged.
  for (size_t n = 0; n < bt.size(); ++n) {
    std::string msg;
    const ob_status s = statusOf([&] { m.readBinaryBuffer(bt.data(), n); }, &msg);
    CHECK_MSG(s == OB_FORMAT, ".bt truncated to ", n, ": ", ob_status_str(s));
    if (n > 200) CHECK_MSG(msg.find("offset") != std::string::npos, ".bt truncated to ", n, ": ", msg);
    ++g_hostile;
  }
  CHECK(m.size() == 17);
  for (size_t n = 0; n < ot.size(); ++n) {
    std::string msg;
    const ob_status s = statusOf([&] { octobatch::Map::readBuffer(ot.data(), n); }, &msg);
    CHECK_MSG(s == OB_FORMAT, ".ot truncated to ", n, ": ", ob_status_str(s));
    if (n > 200) CHECK_MSG(msg.find("offset") != std::string::npos, ".ot truncated to ", n, ": ", msg);
    ++g_hostile;
  }
  // Seeded random bit flips and garbage bytes.
  test::Rng rng(31337);
  for (int i = 0; i < 4000; ++i) {
    std::string b = bt, o = ot;
    const int flips = 1 + int(rng.below(3));
    for (int f = 0; f < flips; ++f) {
      const size_t bit = rng.below(8 * b.size());
      b[bit / 8] = char(b[bit / 8] ^ (1 << (bit % 8)));
      const size_t obit = rng.below(8 * o.size());
      o[obit / 8] = char(o[obit / 8] ^ (1 << (obit % 8)));
    }
    if (i % 10 == 0) {  // a run of garbage bytes
      const size_t at = rng.below(b.size()), len = 1 + rng.below(16);
      for (size_t k = at; k < std::min(b.size(), at + len); ++k) b[k] = char(rng.below(256));
    }
    octobatch::Map fresh(0.3);
    hostileBt(test::str(".bt flip ", i), b, fresh);
    hostileOt(test::str(".ot flip ", i), o);
  }
  // Absurd headers.
  const size_t data_bt = bt.find("\ndata\n") + 6, data_ot = ot.find("\ndata\n") + 6;
  auto withHeader = [](const std::string& file, size_t data, const std::string& from, const std::string& to) {
    std::string h = file.substr(0, data);
    const size_t at = h.find(from);
    if (at != std::string::npos) h.replace(at, from.size(), to);
    return h + file.substr(data);
  };
  const std::string size_line = test::str("size ", small->size());
  const std::vector<std::pair<std::string, std::string>> edits = {
      {size_line, "size 1152921504606846976"},
      {size_line, "size 18446744073709551615"},
      {size_line, "size 99999999999999999999999"},
      {size_line, "size -1"},
      {size_line, "size 1"},
      {"res 0.5", "res 0"},
      {"res 0.5", "res -0.5"},
      {"res 0.5", "res 1e-320"},
      {"res 0.5", "res 1e300"},
      {"res 0.5", "res nan"},
      {"res 0.5", "res inf"},
      {"res 0.5", "res 0.5.5"},
      {"id OcTree", "id " + std::string(100000, 'X')},
      {"data\n", "dat\n"},
      {"# Octomap", "#Octomap"},
  };
  for (const auto& e : edits) {
    octobatch::Map fresh(0.3);
    hostileBt(".bt header '" + e.second.substr(0, 40) + "'", withHeader(bt, data_bt, e.first, e.second), fresh);
    hostileOt(".ot header '" + e.second.substr(0, 40) + "'", withHeader(ot, data_ot, e.first, e.second));
    std::string msg;
    octobatch::Map f2(0.3);
    const ob_status s = statusOf(
        [&] {
          const std::string b = withHeader(bt, data_bt, e.first, e.second);
          f2.readBinaryBuffer(b.data(), b.size());
        },
        &msg);
    // OctoMap accepts any id in a .bt, and so does the map; a huge resolution is valid.
    CHECK_MSG(s == OB_FORMAT || e.first == "id OcTree" || e.second == "res 1e300", ".bt header '", e.second.substr(0, 40), "': ",
              ob_status_str(s));
  }
  // An .ot that is a .bt and the other way round; OctoMap's old binary header with bad values.
  CHECK(statusOf([&] { octobatch::Map::readBuffer(bt.data(), bt.size()); }) == OB_FORMAT);
  CHECK(statusOf([&] { m.readBinaryBuffer(ot.data(), ot.size()); }) == OB_FORMAT);
  std::string legacy(4 + 8 + 4, '\0');
  const int type = 3;
  const double res = -1;
  std::memcpy(&legacy[0], &type, 4);
  std::memcpy(&legacy[4], &res, 8);
  CHECK(statusOf([&] { m.readBinaryBuffer(legacy.data(), legacy.size()); }) == OB_FORMAT);
  CHECK(m.size() == 17);
}

void statuses() {
  ob_map* m = nullptr;
  CHECK(ob_map_new(0.0, nullptr, &m) == OB_INVALID_ARGUMENT && m == nullptr);
  CHECK(ob_map_new(std::nan(""), nullptr, &m) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_new(0.1, nullptr, nullptr) == OB_NULL_ARGUMENT);
  CHECK(ob_map_new(0.1, nullptr, &m) == OB_OK && m);
  CHECK(ob_map_set_prob_hit(m, 1.5) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_set_prob_hit(m, 0.3) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_set_prob_miss(m, 0.7) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_set_clamping_thres_min(m, 0.0) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_set_occupancy_thres(m, std::nan("")) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_set_prob_hit(nullptr, 0.7) == OB_NULL_ARGUMENT);
  const float far[3] = {1e7f, 0, 0}, nan3[3] = {std::nanf(""), 0, 0};
  CHECK(ob_map_update_node_point(m, far, 1.0f, false, nullptr) == OB_OUT_OF_RANGE);
  CHECK(ob_map_update_node_point(m, nan3, 1.0f, false, nullptr) == OB_OUT_OF_RANGE);
  CHECK(ob_map_set_bbx_min(m, far) == OB_OUT_OF_RANGE);
  size_t n = 1;
  CHECK(ob_map_size(m, &n) == OB_OK && n == 0);
  bool found = true;
  ob_node node;
  CHECK(ob_map_search(m, ob_key{{1, 2, 3}}, 17, &found, &node) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_read_binary(m, "/nonexistent/file.bt") == OB_IO);
  CHECK(ob_map_write(m, "/nonexistent/dir/file.ot") == OB_IO);
  CHECK(ob_map_write_binary(m, nullptr) == OB_NULL_ARGUMENT);
  ob_map* r = nullptr;
  CHECK(ob_map_read("/nonexistent/file.ot", nullptr, &r) == OB_IO && r == nullptr);
  CHECK(ob_map_read_buffer(nullptr, 5, nullptr, &r) == OB_NULL_ARGUMENT);
  CHECK(ob_map_read_buffer(nullptr, 0, nullptr, &r) == OB_FORMAT);
  CHECK(std::string(ob_last_error_message()).find("first line") != std::string::npos);
  ob_map_free(m);
  ob_map_free(nullptr);
  ob_leaves_free(nullptr);
  ob_bytes_free(nullptr);
  // The C++ layer throws octobatch::Error with the status.
  CHECK(statusOf([] { octobatch::Map bad(-1.0); }) == OB_INVALID_ARGUMENT);
  CHECK(statusOf([] { octobatch::Map::read("/nonexistent/file.ot"); }) == OB_IO);
  CHECK(statusOf([] { octobatch::Map named("/nonexistent/file.bt"); }) == OB_IO);
}

}  // namespace

int main() {
  test::Stopwatch w;
  for (double res : {0.05, 0.2}) {
    std::unique_ptr<octomap::OcTree> t = sampleTree(res);
    octomapToMap(*t, test::str("sphere ", res));
    octobatch::Map m = octobatch::Map::fromOcTree(*t);
    m.setProbHit(0.8);
    m.setClampingThresMax(0.95);
    mapToOctomap(m, test::str("sphere ", res, " map"));
  }
  octomap::OcTree empty(0.1);
  octomapToMap(empty, "empty tree");
  octobatch::Map none(0.1);
  mapToOctomap(none, "empty map");
  if (test::haveData({"geb079.bt"}, "geb079.bt read and written")) {
    octomap::OcTree geb(0.1);
    {
      maptest::QuietStderr quiet;
      CHECK(geb.readBinary(test::dataPath("geb079.bt")));
    }
    octobatch::Map m(0.1);
    m.readBinary(test::dataPath("geb079.bt"));
    maptest::compareMap("geb079.bt", geb, m);
    octomapToMap(geb, "geb079.bt");
    mapToOctomap(m, "geb079.bt map");
  }
  hostile();
  statuses();
  std::printf("test_map_files: %ld hostile inputs, %ld failures, %.1f s\n", g_hostile, test::failureCount(),
              w.seconds());
  return test::result();
}
