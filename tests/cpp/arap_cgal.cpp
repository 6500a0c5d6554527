// arap_cgal: CGAL 5.5 ORIGINAL_ARAP as the reference for morphwatt's ARAP (`morphwatt morph
// --method arap --weights cotan`). CGAL only (Surface_mesh_deformation + Eigen), one TU.
//
//   arap_cgal handles MESH OUT.json
//       Writes the peerbench constraint set (../shared/peerbench/cxx/deform_cgal.cpp): z sorted,
//       p10 = s[n/10], p90 = s[(n*9)/10], H = zmax - zmin; fixed = vertices with z < p10;
//       handle = z > p90, target = rotated 30 degrees about the y axis through the handle
//       centroid, then moved +0.1*H along x. Schema (0-based indices in the file's vertex order):
//         {"fixed":[i,...], "moved":[{"index":i,"position":[x,y,z]},...]}
//
//   arap_cgal compare MESH H.json ITERATIONS OTHER.off [--max-rel R] [--write-cgal OUT.off]
//       Deforms MESH with CGAL (ROI = all vertices, control = fixed + moved, fixed targets = their
//       original positions, deform(ITERATIONS, 0.0)), reads OTHER.off (same vertex order and
//       count) and prints, one "name value" per line: rms_distance, aabb_diagonal (of the
//       undeformed MESH), rms_over_diag, max_distance, cgal_rms_displacement, plus diagnostics
//       (other_rms_displacement, constraint errors of OTHER, CGAL timings).
//       Exit 1 if rms_over_diag > R (default 1e-3), OTHER has a NaN/inf, or the counts differ.
//
// Exit status: 0 ok, 1 comparison failed, 2 usage, missing/unreadable file or parse error.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/Surface_mesh_deformation.h>

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef K::Point_3 Point;
typedef CGAL::Surface_mesh<Point> Mesh;
typedef Mesh::Vertex_index VI;
typedef CGAL::Surface_mesh_deformation<Mesh, CGAL::Default, CGAL::Default, CGAL::ORIGINAL_ARAP> Deform;

namespace {

// An error that is the input's fault (usage, missing file, parse): exit 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void load_mesh(const std::string& path, Mesh& m) {
  std::ifstream probe(path);
  if (!probe) throw InputError(path + ": cannot open: " + std::strerror(errno));
  probe.close();
  if (!CGAL::IO::read_polygon_mesh(path, m) || m.number_of_vertices() == 0)
    throw InputError(path + ": CGAL::IO::read_polygon_mesh could not read a polygon mesh");
  if (!CGAL::is_triangle_mesh(m)) throw InputError(path + ": not a triangle mesh");
  // A freshly read Surface_mesh has vertex indices 0..n-1 in file order; rely on that.
  size_t k = 0;
  for (VI v : m.vertices())
    if ((size_t)v != k++) throw InputError(path + ": unexpected vertex numbering after reading");
}

struct Handles {
  std::vector<size_t> fixed;
  std::vector<size_t> moved;
  std::vector<Point> target;
};

// The constraint set of peerbench's deform_cgal.cpp.
Handles peer_handles(const Mesh& m) {
  std::vector<double> s;
  for (VI v : m.vertices()) s.push_back(m.point(v).z());
  std::sort(s.begin(), s.end());
  const double H = s.back() - s.front();
  const double p10 = s[s.size() / 10], p90 = s[(s.size() * 9) / 10];
  Handles h;
  double cx = 0, cy = 0, cz = 0;
  for (VI v : m.vertices()) {
    const Point& p = m.point(v);
    if (p.z() < p10) h.fixed.push_back((size_t)v);
    else if (p.z() > p90) { h.moved.push_back((size_t)v); cx += p.x(); cy += p.y(); cz += p.z(); }
  }
  if (h.moved.empty()) throw InputError("no vertex above the 90th z percentile (flat mesh?)");
  cx /= h.moved.size(); cy /= h.moved.size(); cz /= h.moved.size();
  (void)cy;
  const double a = 30.0 * M_PI / 180.0, ca = std::cos(a), sa = std::sin(a);
  for (size_t i : h.moved) {
    const Point& p = m.point(VI((Mesh::size_type)i));
    double dx = p.x() - cx, dz = p.z() - cz;  // rotation about the y axis through the centroid
    h.target.push_back(Point(cx + ca * dx + sa * dz + 0.1 * H, p.y(), cz - sa * dx + ca * dz));
  }
  return h;
}

void write_handles(const Handles& h, const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(path + ": cannot create: " + std::strerror(errno));
  std::fprintf(f, "{\"fixed\":[");
  for (size_t k = 0; k < h.fixed.size(); ++k) std::fprintf(f, "%s%zu", k ? "," : "", h.fixed[k]);
  std::fprintf(f, "],\n\"moved\":[");
  for (size_t k = 0; k < h.moved.size(); ++k) {
    const Point& p = h.target[k];
    std::fprintf(f, "%s\n{\"index\":%zu,\"position\":[%.17g,%.17g,%.17g]}", k ? "," : "", h.moved[k],
                 p.x(), p.y(), p.z());
  }
  std::fprintf(f, "\n]}\n");
  if (std::fclose(f) != 0) throw InputError(path + ": write failed");
}

double parse_double(const std::string& s, const std::string& what) {
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  double x = std::strtod(b, &e);
  if (e == b || *e != '\0' || errno == ERANGE || !std::isfinite(x))
    throw InputError(what + ": not a finite number: '" + s + "'");
  return x;
}

size_t parse_index(const std::string& s, size_t n, const std::string& what) {
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  long long x = std::strtoll(b, &e, 10);
  if (e == b || *e != '\0' || errno == ERANGE) throw InputError(what + ": not an integer: '" + s + "'");
  if (x < 0 || (unsigned long long)x >= n)
    throw InputError(what + ": vertex index " + s + " out of range (" + std::to_string(n) + " vertices)");
  return (size_t)x;
}

Handles read_handles(const std::string& path, size_t n) {
  namespace pt = boost::property_tree;
  pt::ptree root;
  try {
    pt::read_json(path, root);
  } catch (const pt::json_parser_error& e) {
    throw InputError(std::string("handles: ") + e.what());
  }
  Handles h;
  std::vector<char> used(n, 0);
  auto mark = [&](size_t i, const std::string& what) {
    if (used[i]) throw InputError(path + ": " + what + ": vertex " + std::to_string(i) + " constrained twice");
    used[i] = 1;
  };
  if (auto fixed = root.get_child_optional("fixed")) {
    for (const auto& kv : *fixed) {
      size_t i = parse_index(kv.second.data(), n, path + ": fixed");
      mark(i, "fixed");
      h.fixed.push_back(i);
    }
  }
  auto moved = root.get_child_optional("moved");
  if (!moved) throw InputError(path + ": no \"moved\" array");
  for (const auto& kv : *moved) {
    auto idx = kv.second.get_optional<std::string>("index");
    auto pos = kv.second.get_child_optional("position");
    if (!idx || !pos) throw InputError(path + ": a \"moved\" entry lacks \"index\" or \"position\"");
    size_t i = parse_index(*idx, n, path + ": moved index");
    mark(i, "moved");
    std::vector<double> c;
    for (const auto& x : *pos) c.push_back(parse_double(x.second.data(), path + ": moved position"));
    if (c.size() != 3) throw InputError(path + ": moved " + *idx + ": position needs 3 numbers");
    h.moved.push_back(i);
    h.target.push_back(Point(c[0], c[1], c[2]));
  }
  if (root.get_child_optional("roi"))
    std::fprintf(stderr, "arap_cgal: warning: %s: \"roi\" ignored (the ROI is all vertices)\n", path.c_str());
  if (h.moved.empty() && h.fixed.empty()) throw InputError(path + ": no constraints");
  return h;
}

// Plain ASCII OFF reader, points only (faces counted), that keeps NaN/inf (strtod) so that a
// NaN in morphwatt's output is reported as such rather than as a parse error.
std::vector<Point> read_off_points(const std::string& path, size_t* nfaces) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open: " + std::strerror(errno));
  std::vector<std::string> tok;
  std::string line;
  while (std::getline(in, line)) {
    size_t hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream ls(line);
    std::string t;
    while (ls >> t) tok.push_back(t);
  }
  size_t k = 0;
  auto next = [&](const char* what) -> const std::string& {
    if (k >= tok.size()) throw InputError(path + ": unexpected end of file (reading " + what + ")");
    return tok[k++];
  };
  std::string head = next("header");
  if (head != "OFF") {
    // "OFFnv nf ne" glued is not written by anyone we care about; only plain OFF is accepted.
    throw InputError(path + ": not an ASCII OFF file (header '" + head + "')");
  }
  auto count = [&](const char* what) {
    const std::string& s = next(what);
    char* e = nullptr;
    long long x = std::strtoll(s.c_str(), &e, 10);
    if (e == s.c_str() || *e != '\0' || x < 0) throw InputError(path + ": bad " + what + " '" + s + "'");
    return (size_t)x;
  };
  size_t nv = count("vertex count"), nf = count("face count");
  (void)count("edge count");
  std::vector<Point> pts;
  pts.reserve(nv);
  for (size_t i = 0; i < nv; ++i) {
    double c[3];
    for (int d = 0; d < 3; ++d) {
      const std::string& s = next("vertex coordinates");
      char* e = nullptr;
      c[d] = std::strtod(s.c_str(), &e);
      if (e == s.c_str() || *e != '\0')
        throw InputError(path + ": vertex " + std::to_string(i) + ": not a number: '" + s + "'");
    }
    pts.push_back(Point(c[0], c[1], c[2]));
  }
  *nfaces = nf;
  return pts;
}

int cmd_handles(int argc, char** argv) {
  if (argc != 4) throw InputError("usage: arap_cgal handles MESH OUT.json");
  Mesh m;
  load_mesh(argv[2], m);
  Handles h = peer_handles(m);
  write_handles(h, argv[3]);
  std::printf("vertices %zu\nfixed %zu\nmoved %zu\nwritten %s\n", (size_t)m.number_of_vertices(), h.fixed.size(),
              h.moved.size(), argv[3]);
  return 0;
}

int cmd_compare(int argc, char** argv) {
  const char* usage = "usage: arap_cgal compare MESH H.json ITERATIONS OTHER.off [--max-rel R] [--write-cgal OUT.off]";
  if (argc < 6) throw InputError(usage);
  const std::string mesh_path = argv[2], h_path = argv[3], other_path = argv[5];
  char* e = nullptr;
  long iters = std::strtol(argv[4], &e, 10);
  if (*argv[4] == '\0' || *e != '\0' || iters < 1 || iters > 100000)
    throw InputError(std::string("ITERATIONS must be a positive integer, got '") + argv[4] + "'");
  double max_rel = 1e-3;
  std::string write_cgal;
  for (int a = 6; a < argc; ++a) {
    std::string o = argv[a];
    if (o == "--max-rel" && a + 1 < argc) max_rel = parse_double(argv[++a], "--max-rel");
    else if (o == "--write-cgal" && a + 1 < argc) write_cgal = argv[++a];
    else throw InputError("unknown or incomplete option '" + o + "'\n" + usage);
  }

  Mesh m0;
  load_mesh(mesh_path, m0);
  const size_t n = m0.number_of_vertices();
  Handles h = read_handles(h_path, n);
  size_t other_faces = 0;
  std::vector<Point> other = read_off_points(other_path, &other_faces);  // read early: fail before the solve

  // ---- CGAL reference
  Mesh m = m0;
  double t0 = now_s();
  Deform def(m);
  def.insert_roi_vertices(vertices(m).begin(), vertices(m).end());
  for (size_t i : h.fixed) def.insert_control_vertex(VI((Mesh::size_type)i));
  for (size_t i : h.moved) def.insert_control_vertex(VI((Mesh::size_type)i));
  double t1 = now_s();
  if (!def.preprocess()) {
    std::fprintf(stderr, "arap_cgal: CGAL preprocess() failed (singular system?)\n");
    return 2;
  }
  double t2 = now_s();
  for (size_t i : h.fixed) def.set_target_position(VI((Mesh::size_type)i), m0.point(VI((Mesh::size_type)i)));
  for (size_t k = 0; k < h.moved.size(); ++k) def.set_target_position(VI((Mesh::size_type)h.moved[k]), h.target[k]);
  double t3 = now_s();
  def.deform((unsigned)iters, 0.0);
  double t4 = now_s();
  if (!write_cgal.empty() && !CGAL::IO::write_polygon_mesh(write_cgal, m, CGAL::parameters::stream_precision(17)))
    std::fprintf(stderr, "arap_cgal: warning: could not write %s\n", write_cgal.c_str());

  // ---- measures
  CGAL::Bbox_3 bb;
  for (VI v : m0.vertices()) bb += m0.point(v).bbox();
  const double diag = std::sqrt((bb.xmax() - bb.xmin()) * (bb.xmax() - bb.xmin()) +
                                (bb.ymax() - bb.ymin()) * (bb.ymax() - bb.ymin()) +
                                (bb.zmax() - bb.zmin()) * (bb.zmax() - bb.zmin()));
  double cgal_disp = 0;
  for (VI v : m.vertices()) cgal_disp += CGAL::squared_distance(m.point(v), m0.point(v));
  cgal_disp = std::sqrt(cgal_disp / n);

  std::printf("vertices %zu\nfixed %zu\nmoved %zu\niterations %ld\n", n, h.fixed.size(), h.moved.size(), iters);
  std::printf("cgal_setup_s %.4f\ncgal_preprocess_s %.4f\ncgal_deform_s %.4f\n", t1 - t0, t2 - t1, t4 - t3);
  std::printf("aabb_diagonal %.17g\ncgal_rms_displacement %.17g\n", diag, cgal_disp);

  if (other.size() != n) {
    std::printf("FAIL %s has %zu vertices, %s has %zu: not the same vertex order/count\n", other_path.c_str(),
                other.size(), mesh_path.c_str(), n);
    return 1;
  }
  if (other_faces != m0.number_of_faces())
    std::printf("warning %s has %zu faces, %s has %zu\n", other_path.c_str(), other_faces, mesh_path.c_str(),
                (size_t)m0.number_of_faces());
  size_t nonfinite = 0;
  for (const Point& p : other)
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) ++nonfinite;
  if (nonfinite) {
    std::printf("FAIL %s has %zu vertices with NaN/inf coordinates\n", other_path.c_str(), nonfinite);
    return 1;
  }
  double sum2 = 0, maxd = 0, other_disp = 0;
  size_t argmax = 0;
  for (size_t i = 0; i < n; ++i) {
    const Point& c = m.point(VI((Mesh::size_type)i));
    double d2 = CGAL::squared_distance(c, other[i]);
    sum2 += d2;
    if (d2 > maxd * maxd) { maxd = std::sqrt(d2); argmax = i; }
    other_disp += CGAL::squared_distance(other[i], m0.point(VI((Mesh::size_type)i)));
  }
  const double rms = std::sqrt(sum2 / n);
  other_disp = std::sqrt(other_disp / n);
  // How well OTHER meets its hard constraints (a large value here means a different vertex
  // order or constraint set, not a different solver).
  double fixed_err = 0, moved_err = 0;
  for (size_t i : h.fixed) fixed_err = std::max(fixed_err, std::sqrt(CGAL::squared_distance(other[i], m0.point(VI((Mesh::size_type)i)))));
  for (size_t k = 0; k < h.moved.size(); ++k) moved_err = std::max(moved_err, std::sqrt(CGAL::squared_distance(other[h.moved[k]], h.target[k])));
  const double rel = diag > 0 ? rms / diag : rms;
  std::printf("other_rms_displacement %.17g\nother_fixed_max_error %.6g\nother_moved_max_error %.6g\n", other_disp,
              fixed_err, moved_err);
  std::printf("rms_distance %.6g\nrms_over_diag %.6g\nmax_distance %.6g\nmax_over_diag %.6g\nmax_distance_vertex %zu\n",
              rms, rel, maxd, diag > 0 ? maxd / diag : maxd, argmax);
  if (!(rel <= max_rel)) {
    std::printf("FAIL rms_over_diag %.6g > max-rel %.3g\n", rel, max_rel);
    return 1;
  }
  std::printf("PASS rms_over_diag %.6g <= max-rel %.3g\n", rel, max_rel);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::string mode = argc > 1 ? argv[1] : "";
    if (mode == "handles") return cmd_handles(argc, argv);
    if (mode == "compare") return cmd_compare(argc, argv);
    throw InputError("usage: arap_cgal handles MESH OUT.json\n"
                     "       arap_cgal compare MESH H.json ITERATIONS OTHER.off [--max-rel 1e-3] [--write-cgal OUT.off]");
  } catch (const InputError& e) {
    std::fprintf(stderr, "arap_cgal: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "arap_cgal: error: %s\n", e.what());
    return 2;
  }
}
