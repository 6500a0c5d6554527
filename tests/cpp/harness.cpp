// harness.cpp: the C++ peer harness of morphwatt (one translation unit, C++17).
//
//   harness MESHFILE [--expect-area A] [--expect-volume V] [--expect-rel TOL]
//                    [--expect-closed | --expect-open]
//
// MESHFILE is loaded three ways:
//   * morphwatt, through the C ABI (mw_mesh_load with default flags: vertices at
//     exactly the same position welded, unreferenced vertices dropped);
//   * OpenMesh 9: TriMesh_ArrayKernelT with double points and normals, read with
//     OpenMesh::IO::read_mesh;
//   * CGAL 5.5: Surface_mesh<Epick::Point_3> read with CGAL::IO::read_polygon_mesh;
//     when CGAL refuses the file (non-manifold input), it is read as a polygon
//     soup with CGAL::IO::read_polygon_soup instead, and only what a soup allows
//     is compared (see read_cgal()).
// The harness then compares, printing one `PASS|FAIL|SKIP <quantity> ...` line
// per quantity and a final `RESULT` line; the exit status is 1 when any check
// failed (2 for a usage error, 3 when morphwatt itself cannot load the file).
//
// What is compared, exactly:
//   * vertices: morphwatt's vertex count (welded by exact position, unreferenced
//     vertices dropped) == the number of distinct exact positions among the
//     vertices that the peer's faces reference. The peer's vertices are welded
//     here with a std::map over the (x, y, z) doubles compared with `<`, so -0.0
//     and +0.0 weld (they compare equal), exactly as morphwatt's welder does; no
//     tolerance is used. OpenMesh and CGAL keep OBJ/OFF vertices as the file lists
//     them (duplicates and unreferenced ones included); both STL readers merge.
//   * faces: morphwatt's triangle count == the peer's triangle count (peers keep
//     the file's face order; polygons are fan-triangulated from their first
//     corner, as morphwatt does). OpenMesh refuses faces whose corners are the
//     same vertex; those may be missing from it and are accounted for by name.
//   * corners: face by face (matched by index, both keep the file's order), the
//     peer's corner positions == morphwatt's, up to a cyclic rotation of the
//     corners (a peer may start a face at another corner). This is what makes
//     the normal comparison a like-for-like one.
//   * closed: morphwatt `watertight` (every edge has exactly two triangles, no
//     repeated-index triangle) == CGAL::is_closed == OpenMesh "no boundary
//     halfedge". A face a peer refused for a repeated corner makes it open. For
//     input CGAL will not build as a surface mesh, and for OpenMesh after its
//     importer re-added non-manifold faces on duplicated vertices, see read_cgal()
//     and the closedness block in main(). At least one peer must give a verdict.
//   * area: morphwatt `area` vs CGAL PMP::area, relative 1e-9 (OpenMesh has no
//     area or volume function; it is a peer for counts, topology, box, normals).
//   * volume: morphwatt `volume` vs CGAL PMP::volume when both call the mesh
//     closed, relative 1e-9.
//   * aabb: morphwatt `aabb_min/max` vs the box of the peer's referenced
//     vertices, every component within 1e-9 of the diagonal; `diagonal` too.
//   * normals: per face, morphwatt's unit normal vs the normalised cross product
//     (b - a) x (c - a) of the peer's corners taken in morphwatt's corner order;
//     maximum angle, tolerance 1e-9 rad; faces of zero area are skipped.
//   * the optional expectations (analytic shapes, known-open files).
//
// STL and precision. Binary STL stores float32; morphwatt, OpenMesh and CGAL all
// widen each float to double exactly (f32 -> f64 is exact), so for binary STL all
// three must agree bit for bit, and the harness also checks that every morphwatt
// coordinate is a float32 value. OpenMesh's OBJ, OFF and ASCII STL readers,
// however, parse coordinates into float (Vec3f) even when the mesh's points are
// Vec3d: a peer quirk. For those files OpenMesh is compared at float precision:
// its coordinates must be the float32 roundings of morphwatt's (within one float
// ulp, to allow for decimal -> double -> float double rounding), its vertex count
// with morphwatt's vertices welded again after that rounding (the same number
// unless the rounding makes two positions one), its box
// with morphwatt's box rounded to float (rounding is monotonic, so that is exact),
// and its normals within a per-face bound derived from the actual corner
// displacement (see normal_bound()). CGAL reads every format at double precision
// and is held to the plain tolerances.

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "morphwatt.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef K::Point_3 CPoint;
typedef CGAL::Surface_mesh<CPoint> CMesh;

struct OmTraits : OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
typedef OpenMesh::TriMesh_ArrayKernelT<OmTraits> OMesh;

typedef std::array<double, 3> P3;
typedef std::array<std::uint32_t, 3> Tri;

// ---------------------------------------------------------------- reporting

int g_fail = 0, g_pass = 0, g_skip = 0;

void report(const char* verdict, const char* what, const std::string& detail) {
  std::printf("%-4s %-9s %s\n", verdict, what, detail.c_str());
  std::fflush(stdout);
}
void check(bool ok, const char* what, const std::string& detail) {
  (ok ? g_pass : g_fail)++;
  report(ok ? "PASS" : "FAIL", what, detail);
}
void skip(const char* what, const std::string& detail) {
  g_skip++;
  report("SKIP", what, detail);
}
void info(const char* what, const std::string& detail) { report("INFO", what, detail); }

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

double rel_diff(double a, double b) {
  double s = std::max(std::fabs(a), std::fabs(b));
  return s == 0.0 ? 0.0 : std::fabs(a - b) / s;
}

// ---------------------------------------------------------------- geometry

P3 sub(const P3& a, const P3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
P3 cross(const P3& a, const P3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const P3& a, const P3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const P3& a) { return std::sqrt(dot(a, a)); }
// Angle between two non-zero vectors, accurate for tiny angles.
double angle(const P3& a, const P3& b) { return std::atan2(norm(cross(a, b)), dot(a, b)); }

double f32(double x) { return static_cast<double>(static_cast<float>(x)); }
P3 f32(const P3& p) { return {f32(p[0]), f32(p[1]), f32(p[2])}; }

// Is `c` what a float parser may give for the decimal that reads as the double
// `x`? The nearest float to the decimal is f32(x) except in double-rounding
// cases, where it is the float on the other side of x: so accept a float within
// one float ulp of x.
bool float_reading_of(double c, double x) {
  if (c == x) return true;
  if (f32(c) != c) return false;
  float fx = static_cast<float>(x);
  double ulp = std::max(std::fabs(static_cast<double>(std::nextafter(fx, INFINITY)) - fx),
                        std::fabs(fx - static_cast<double>(std::nextafter(fx, -INFINITY))));
  return std::fabs(c - x) <= ulp;
}

// ---------------------------------------------------------------- file format

enum class Fmt { StlBinary, StlAscii, Obj, Off };
const char* fmt_name(Fmt f) {
  switch (f) {
    case Fmt::StlBinary: return "binary STL";
    case Fmt::StlAscii: return "ASCII STL";
    case Fmt::Obj: return "OBJ";
    case Fmt::Off: return "OFF";
  }
  return "?";
}

// The same content rules morphwatt uses (OFF header, binary STL size rule,
// `solid`), OBJ otherwise. Only used to know how precisely OpenMesh reads.
Fmt sniff(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(512, '\0');
  in.read(&head[0], 512);
  head.resize(static_cast<std::size_t>(in.gcount()));
  in.clear();
  in.seekg(0, std::ios::end);
  const std::uint64_t len = static_cast<std::uint64_t>(in.tellg());
  std::size_t s = head.find_first_not_of(" \t\r\n");
  std::string tok = s == std::string::npos ? "" : head.substr(s, head.find_first_of(" \t\r\n", s) - s);
  if (tok.size() >= 3 && tok.size() <= 8 && tok.compare(tok.size() - 3, 3, "OFF") == 0) return Fmt::Off;
  if (len >= 84 && head.size() >= 84) {
    std::uint32_t n;
    std::memcpy(&n, head.data() + 80, 4);  // little-endian host (x86-64)
    if (84 + 50 * static_cast<std::uint64_t>(n) == len) return Fmt::StlBinary;
  }
  if (tok == "solid") return Fmt::StlAscii;
  return Fmt::Obj;
}

// ---------------------------------------------------------------- meshes

// A triangle list as a reader left it: its points (duplicates and unreferenced
// ones included) and its triangles in its own face order.
struct Soup {
  std::vector<P3> pts;
  std::vector<Tri> tris;
};

struct Peer {
  std::string name;
  bool loaded = false;
  std::string how;            // how it was read
  Soup soup;
  bool f32_coords = false;    // the reader rounded coordinates to float
  bool closed = false;
  bool closed_known = false;
  std::string closed_how;
  std::size_t dropped_repeated = 0;  // faces the reader refused (repeated corner)
  // OpenMesh only
  std::size_t readded = 0;      // faces re-added with duplicated vertices (non-manifold)
  std::size_t om_boundary = 0;  // boundary halfedges
  // CGAL only
  bool has_area = false, has_volume = false;
  double area = 0.0, volume = 0.0;
  std::string area_how;
};

struct Mw {
  Soup soup;
  std::vector<P3> normals;
  MwValidation val{};
  MwMeasures meas{};
};

bool mw_ok(MwStatus s, const char* call) {
  if (s == MW_OK) return true;
  std::fprintf(stderr, "morphwatt: %s failed (%u): %s\n", call, static_cast<unsigned>(s), mw_last_error());
  return false;
}

bool load_morphwatt(const std::string& path, Mw& out) {
  if (mw_abi_version() != MW_ABI_VERSION) {
    std::fprintf(stderr, "morphwatt: ABI %u, header says %u\n", mw_abi_version(), MW_ABI_VERSION);
    return false;
  }
  MwMesh* m = nullptr;
  if (!mw_ok(mw_mesh_load(path.c_str(), 0, &m), "mw_mesh_load")) return false;
  bool ok = true;
  size_t nv = 0, nf = 0, need = 0;
  ok = ok && mw_ok(mw_mesh_vertex_count(m, &nv), "mw_mesh_vertex_count");
  ok = ok && mw_ok(mw_mesh_face_count(m, &nf), "mw_mesh_face_count");
  if (ok) {
    std::vector<double> xyz(3 * nv);
    std::vector<std::uint32_t> tri(3 * nf);
    std::vector<double> nrm(3 * nf);
    ok = ok && mw_ok(mw_mesh_copy_vertices(m, xyz.data(), xyz.size(), &need), "mw_mesh_copy_vertices") &&
         need == xyz.size();
    ok = ok && mw_ok(mw_mesh_copy_faces(m, tri.data(), tri.size(), &need), "mw_mesh_copy_faces") &&
         need == tri.size();
    ok = ok && mw_ok(mw_mesh_copy_face_normals(m, nrm.data(), nrm.size(), &need), "mw_mesh_copy_face_normals") &&
         need == nrm.size();
    ok = ok && mw_ok(mw_mesh_validate(m, &out.val), "mw_mesh_validate");
    ok = ok && mw_ok(mw_mesh_measure(m, &out.meas), "mw_mesh_measure");
    if (ok) {
      for (size_t i = 0; i < nv; ++i) out.soup.pts.push_back({xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]});
      for (size_t i = 0; i < nf; ++i) {
        out.soup.tris.push_back({tri[3 * i], tri[3 * i + 1], tri[3 * i + 2]});
        out.normals.push_back({nrm[3 * i], nrm[3 * i + 1], nrm[3 * i + 2]});
      }
    }
  }
  mw_mesh_free(m);
  return ok;
}

// Fan-triangulate a polygon from its first corner (morphwatt, tobj and OpenMesh
// do the same), appending to `out`.
template <class Poly>
void fan(const Poly& poly, std::vector<Tri>& out) {
  for (std::size_t j = 1; j + 1 < poly.size(); ++j)
    out.push_back({static_cast<std::uint32_t>(poly[0]), static_cast<std::uint32_t>(poly[j]),
                   static_cast<std::uint32_t>(poly[j + 1])});
}

// OpenMesh. Quirks handled here:
//  * its OFF reader stops at a `#` comment line after the header and returns
//    true with an empty mesh (morphwatt writes `# written by morphwatt` there):
//    OFF files are handed to it from memory with comments cut out;
//  * its OFF reader also misreads per-face colours after the indices of a plain
//    `OFF` file (morphwatt writes none; not worked around);
//  * its OBJ/OFF/ASCII STL readers round coordinates to float (see the top);
//  * its importer refuses faces with a repeated vertex, and re-adds faces that
//    would make an edge or vertex non-manifold with duplicated vertices (the
//    weld by position undoes that; the face order is kept; the face status
//    property marks them). A refused polygon leaves the part of its fan that
//    went in before the refusal behind; that is not undone (every test file is
//    triangles).
Peer read_openmesh(const std::string& path, Fmt format) {
  Peer p;
  p.name = "OpenMesh";
  OMesh m;
  m.request_face_status();  // the importer marks the faces it had to re-add
  OpenMesh::IO::Options opt;
  if (format == Fmt::Off) {
    std::ifstream in(path, std::ios::binary);
    std::string text, line;
    while (std::getline(in, line)) {
      std::size_t h = line.find('#');
      if (h != std::string::npos) line.erase(h);
      text += line;
      text += '\n';
    }
    std::istringstream is(text);
    p.loaded = OpenMesh::IO::read_mesh(m, is, "off", opt);
    p.how = "read_mesh (OFF from memory, comments cut)";
  } else {
    p.loaded = OpenMesh::IO::read_mesh(m, path, opt);
    p.how = "read_mesh";
  }
  if (!p.loaded) return p;
  p.f32_coords = format != Fmt::StlBinary;
  for (auto v : m.vertices()) {
    const auto& q = m.point(v);
    p.soup.pts.push_back({q[0], q[1], q[2]});
  }
  for (auto f : m.faces()) {
    std::vector<int> poly;
    for (auto v : m.fv_range(f)) poly.push_back(v.idx());
    fan(poly, p.soup.tris);
  }
  std::size_t boundary = 0;
  for (auto h : m.halfedges())
    if (m.is_boundary(h)) ++boundary;
  for (auto f : m.faces())
    if (m.status(f).fixed_nonmanifold()) ++p.readded;
  // Closedness is decided in main(), once the alignment has counted the faces
  // OpenMesh refused for a repeated corner.
  p.om_boundary = boundary;
  p.closed = boundary == 0 && m.n_faces() > 0;
  p.closed_how = fmt("%zu boundary halfedges", boundary);
  return p;
}

// Fill `p` from a CGAL triangle mesh: points, triangles, is_closed, PMP::area,
// PMP::volume (closed meshes only).
void take_cgal_mesh(const CMesh& sm, Peer& p) {
  p.loaded = true;
  for (auto v : sm.vertices()) {
    if (v.idx() != p.soup.pts.size()) { p.loaded = false; return; }  // indices are dense (nothing removed)
    const CPoint& q = sm.point(v);
    p.soup.pts.push_back({q.x(), q.y(), q.z()});
  }
  for (auto f : sm.faces()) {
    std::vector<std::size_t> poly;
    for (auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) poly.push_back(v.idx());
    fan(poly, p.soup.tris);
  }
  p.closed_known = true;
  p.closed = CGAL::is_closed(sm) && sm.number_of_faces() > 0;
  p.closed_how = "CGAL::is_closed";
  p.has_area = true;
  p.area = PMP::area(sm);
  p.area_how = "PMP::area";
  if (p.closed) {
    p.has_volume = true;
    p.volume = PMP::volume(sm);
  }
}

// CGAL. CGAL::IO::read_polygon_mesh into a Surface_mesh first (faces and
// vertices in file order). If CGAL refuses the file (it will not build a
// non-manifold edge or vertex, a face with a repeated corner, or neighbours of
// opposite orientation), or the mesh has non-triangle faces, the file is read
// again with CGAL::IO::read_polygon_soup (same points, same face order) and its
// polygons are fan-triangulated from their first corner, as morphwatt does. Then:
//  * if that triangle soup is a polygon mesh (PMP::is_polygon_soup_a_polygon_mesh),
//    it is built into a Surface_mesh as is and treated like a direct read;
//  * otherwise ("CGAL: not a valid surface mesh") area is summed over the soup's
//    triangles with the kernel's squared_area (what PMP::area does per face),
//    volume is not compared, and closedness is judged this way: faces with a
//    repeated corner are set aside (they make the mesh open in morphwatt's sense,
//    where such a face has no edges), the rest is oriented with
//    PMP::orient_polygon_soup, which duplicates points so that the soup becomes a
//    manifold mesh, and the result is built into a Surface_mesh. The soup is
//    closed when nothing was set aside, CGAL::is_closed holds, and no edge was
//    split (no two edges of the repaired mesh join the same two positions: a
//    split edge was a non-manifold one). Points duplicated at a non-manifold
//    vertex alone do not open the mesh: morphwatt's `watertight` is about edges
//    (every edge has exactly two faces), not vertices. (A non-orientable soup,
//    where orientation forces a split, would count as open: none is tested.)
Peer read_cgal(const std::string& path) {
  Peer p;
  p.name = "CGAL";
  {
    CMesh sm;
    if (CGAL::IO::read_polygon_mesh(path, sm) && CGAL::is_triangle_mesh(sm)) {
      p.how = "read_polygon_mesh";
      take_cgal_mesh(sm, p);
      return p;
    }
  }
  std::vector<CPoint> pts;
  std::vector<std::vector<std::size_t>> polys;
  if (!CGAL::IO::read_polygon_soup(path, pts, polys)) return p;
  std::vector<std::vector<std::size_t>> tris;
  {
    std::vector<Tri> t;
    for (const auto& poly : polys) fan(poly, t);
    for (const Tri& x : t) tris.push_back({x[0], x[1], x[2]});
  }
  if (PMP::is_polygon_soup_a_polygon_mesh(tris)) {
    CMesh sm;
    PMP::polygon_soup_to_polygon_mesh(pts, tris, sm);
    p.how = "read_polygon_soup, fan-triangulated, polygon_soup_to_polygon_mesh";
    take_cgal_mesh(sm, p);
    return p;
  }
  p.loaded = true;
  p.how = "skipped read_polygon_mesh, not a valid surface mesh; read as a polygon soup";
  for (const CPoint& q : pts) p.soup.pts.push_back({q.x(), q.y(), q.z()});
  for (const auto& t : tris)
    p.soup.tris.push_back({static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                           static_cast<std::uint32_t>(t[2])});
  p.has_area = true;
  p.area = 0.0;
  for (const Tri& t : p.soup.tris)
    p.area += CGAL::approximate_sqrt(CGAL::squared_area(pts[t[0]], pts[t[1]], pts[t[2]]));
  p.area_how = "sum of soup triangle areas";
  // Closedness through orient_polygon_soup.
  std::vector<CPoint> opts = pts;
  std::vector<std::vector<std::size_t>> otris;
  std::size_t repeated = 0;
  for (const auto& t : tris) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) { ++repeated; continue; }
    otris.push_back(t);
  }
  const bool kept_points = PMP::orient_polygon_soup(opts, otris);
  if (!PMP::is_polygon_soup_a_polygon_mesh(otris)) {
    p.closed_how = "soup is not a polygon mesh even after orient_polygon_soup";
    return p;
  }
  CMesh om;
  PMP::polygon_soup_to_polygon_mesh(opts, otris, om);
  std::map<std::pair<P3, P3>, int> edge_uses;
  for (auto e : om.edges()) {
    const CPoint& a = om.point(om.source(om.halfedge(e)));
    const CPoint& b = om.point(om.target(om.halfedge(e)));
    P3 pa = {a.x(), a.y(), a.z()}, pb = {b.x(), b.y(), b.z()};
    ++edge_uses[pa < pb ? std::make_pair(pa, pb) : std::make_pair(pb, pa)];
  }
  std::size_t split = 0;
  for (const auto& kv : edge_uses)
    if (kv.second > 1) ++split;
  const bool is_closed = CGAL::is_closed(om);
  p.closed_known = true;
  p.closed = repeated == 0 && split == 0 && is_closed && om.number_of_faces() > 0;
  p.closed_how = fmt("soup: %zu repeated-corner faces set aside; orient_polygon_soup %s (%zu -> %zu points), "
                     "%zu edges split; CGAL::is_closed of the repaired mesh %s",
                     repeated, kept_points ? "kept every point" : "duplicated points", pts.size(), opts.size(), split,
                     is_closed ? "yes" : "no");
  return p;
}

// ---------------------------------------------------------------- comparisons

struct Welded {
  std::size_t distinct = 0;      // distinct positions among referenced vertices
  std::size_t referenced = 0;    // referenced vertex indices
  std::size_t unreferenced = 0;  // vertices no face uses
  P3 lo{0, 0, 0}, hi{0, 0, 0};   // box of the referenced vertices
};

// Weld by exact position (std::map with `<` on doubles: -0.0 == +0.0, no
// tolerance) over the referenced vertices only. `round32` rounds positions to
// float first (used for morphwatt's side of the OpenMesh float comparison).
Welded weld(const Soup& s, bool round32 = false) {
  Welded w;
  std::vector<char> used(s.pts.size(), 0);
  for (const Tri& t : s.tris)
    for (std::uint32_t i : t)
      if (i < used.size()) used[i] = 1;
  std::map<P3, std::size_t> seen;
  bool first = true;
  for (std::size_t i = 0; i < s.pts.size(); ++i) {
    if (!used[i]) { ++w.unreferenced; continue; }
    ++w.referenced;
    P3 q = round32 ? f32(s.pts[i]) : s.pts[i];
    seen.emplace(q, seen.size());
    for (int k = 0; k < 3; ++k) {
      if (first || q[k] < w.lo[k]) w.lo[k] = q[k];
      if (first || q[k] > w.hi[k]) w.hi[k] = q[k];
    }
    first = false;
  }
  w.distinct = seen.size();
  return w;
}

// A morphwatt face matched with a peer face: `rot` is the peer corner that holds
// morphwatt's first corner.
struct Pair {
  std::size_t mw, peer;
  int rot;
};

struct Alignment {
  std::vector<Pair> pairs;
  std::size_t skipped_repeated = 0;  // morphwatt faces the peer refused (repeated corner)
  std::size_t mismatched = 0;        // faces whose corners do not agree
  std::string first_bad;
};

bool same_pos(const P3& peer, const P3& mw, bool peer_f32) {
  if (!peer_f32) return peer == mw;
  return float_reading_of(peer[0], mw[0]) && float_reading_of(peer[1], mw[1]) && float_reading_of(peer[2], mw[2]);
}

int rotation(const Soup& mw, std::size_t i, const Soup& peer, std::size_t j, bool peer_f32) {
  const Tri& a = mw.tris[i];
  const Tri& b = peer.tris[j];
  for (int r = 0; r < 3; ++r) {
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) ok = same_pos(peer.pts[b[(r + k) % 3]], mw.pts[a[k]], peer_f32);
    if (ok) return r;
  }
  return -1;
}

// Does morphwatt's face i have two corners at the same position, as the peer
// sees positions? (Such faces are the ones OpenMesh's importer refuses.)
bool repeated_corner(const Soup& mw, std::size_t i, bool peer_f32) {
  const Tri& t = mw.tris[i];
  P3 a = mw.pts[t[0]], b = mw.pts[t[1]], c = mw.pts[t[2]];
  if (peer_f32) { a = f32(a); b = f32(b); c = f32(c); }
  return a == b || b == c || a == c;
}

// Match faces by index when the counts agree; when the peer has fewer faces, walk
// both lists in order and let a morphwatt face go unmatched only if it has a
// repeated corner (a face the peer's reader refuses).
Alignment align(const Soup& mw, const Soup& peer, bool peer_f32) {
  Alignment al;
  auto bad = [&](std::size_t i, std::size_t j) {
    if (al.mismatched++ == 0) al.first_bad = fmt("morphwatt face %zu vs peer face %zu", i, j);
  };
  if (peer.tris.size() == mw.tris.size()) {
    for (std::size_t i = 0; i < mw.tris.size(); ++i) {
      int r = rotation(mw, i, peer, i, peer_f32);
      if (r < 0) bad(i, i);
      else al.pairs.push_back({i, i, r});
    }
    return al;
  }
  std::size_t i = 0;
  for (std::size_t j = 0; j < peer.tris.size(); ++j) {
    int r = -1;
    while (i < mw.tris.size() && (r = rotation(mw, i, peer, j, peer_f32)) < 0 && repeated_corner(mw, i, peer_f32)) {
      ++al.skipped_repeated;
      ++i;
    }
    if (i >= mw.tris.size()) { bad(i, j); al.mismatched += peer.tris.size() - j - 1; break; }
    if (r < 0) { bad(i, j); ++i; continue; }
    al.pairs.push_back({i, j, r});
    ++i;
  }
  for (; i < mw.tris.size(); ++i) {
    if (repeated_corner(mw, i, peer_f32)) ++al.skipped_repeated;
    else bad(i, peer.tris.size());
  }
  return al;
}

// Bound on the angle between the normals of triangle (a, b, c) and of the same
// triangle with each corner moved by at most `d` (the largest actual corner
// displacement): N' - N = (Db - Da) x (c - a) + (b - a) x (Dc - Da) + (Db - Da) x (Dc - Da),
// so |N' - N| <= 2d(|ab| + |ac|) + 4d^2, and sin(angle) <= |N' - N| / |N|.
// Adds an allowance for the double rounding of the two cross products. Returns
// a negative value when the bound says nothing (the face may flip).
double normal_bound(const P3& a, const P3& b, const P3& c, double d) {
  P3 ab = sub(b, a), ac = sub(c, a);
  double n = norm(cross(ab, ac));
  if (n == 0.0) return -1.0;
  double r = (2.0 * d * (norm(ab) + norm(ac)) + 4.0 * d * d) / n;
  if (r >= 1.0) return -1.0;
  return std::asin(r) * 1.01 + 16.0 * 2.220446049250313e-16 * norm(ab) * norm(ac) / n + 1e-15;
}

void compare_normals(const Mw& mw, const Peer& p, const Alignment& al, double tol, double& worst_out,
                     std::string& line, bool& ok) {
  double worst = 0.0, worst_ratio = 0.0, worst_unit = 0.0;
  std::size_t compared = 0, zero = 0, one_zero = 0, unbounded = 0, over = 0;
  std::size_t worst_face = 0;
  for (const Pair& q : al.pairs) {
    const Tri& t = p.soup.tris[q.peer];
    P3 a = p.soup.pts[t[q.rot]], b = p.soup.pts[t[(q.rot + 1) % 3]], c = p.soup.pts[t[(q.rot + 2) % 3]];
    P3 N = cross(sub(b, a), sub(c, a));
    double len = norm(N);
    const P3& n = mw.normals[q.mw];
    double nlen = norm(n);
    if (len == 0.0 || nlen == 0.0) {
      if (len == 0.0 && nlen == 0.0) ++zero;
      else if (p.f32_coords) ++unbounded;  // rounding to float can make or unmake a zero area
      else ++one_zero;
      continue;
    }
    worst_unit = std::max(worst_unit, std::fabs(nlen - 1.0));
    P3 u = {N[0] / len, N[1] / len, N[2] / len};
    double ang = angle(n, u);
    double allowed = tol;
    if (p.f32_coords) {
      const Tri& m = mw.soup.tris[q.mw];
      double d = 0.0;
      for (int k = 0; k < 3; ++k)
        d = std::max(d, norm(sub(p.soup.pts[t[(q.rot + k) % 3]], mw.soup.pts[m[k]])));
      double bnd = normal_bound(mw.soup.pts[m[0]], mw.soup.pts[m[1]], mw.soup.pts[m[2]], d);
      if (bnd < 0.0) { ++unbounded; continue; }
      allowed = std::max(tol, bnd);
      worst_ratio = std::max(worst_ratio, ang / allowed);
    }
    ++compared;
    if (ang > allowed) ++over;
    if (ang > worst) { worst = ang; worst_face = q.mw; }
  }
  worst_out = worst;
  ok = over == 0 && one_zero == 0 && worst_unit <= 1e-12 && compared + zero + unbounded > 0;
  line = fmt("%s: max %.3g rad at face %zu over %zu faces (%zu zero-area skipped", p.name.c_str(), worst, worst_face,
             compared, zero);
  if (p.f32_coords)
    line += fmt(", %zu beyond the float bound skipped; float-input bound per face, worst use %.2g of it", unbounded,
                worst_ratio);
  else
    line += fmt("; tol %.0e", tol);
  line += ")";
  if (one_zero) line += fmt(" %zu faces zero on one side only", one_zero);
  if (over) line += fmt(" %zu faces over tolerance", over);
  if (worst_unit > 1e-12) line += fmt(" morphwatt normal not unit (|n|-1 = %.3g)", worst_unit);
}

struct Args {
  std::string path;
  bool has_area = false, has_volume = false;
  double area = 0, volume = 0, rel = 1e-12;
  int expect_closed = -1;  // -1 unknown, 0 open, 1 closed
};

bool parse_args(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    auto num = [&](double& out) {
      if (i + 1 >= argc) return false;
      char* end = nullptr;
      out = std::strtod(argv[++i], &end);
      return end && *end == '\0' && std::isfinite(out);
    };
    if (s == "--expect-area") { if (!num(a.area)) return false; a.has_area = true; }
    else if (s == "--expect-volume") { if (!num(a.volume)) return false; a.has_volume = true; }
    else if (s == "--expect-rel") { if (!num(a.rel)) return false; }
    else if (s == "--expect-closed") a.expect_closed = 1;
    else if (s == "--expect-open") a.expect_closed = 0;
    else if (!s.empty() && s[0] == '-') return false;
    else if (a.path.empty()) a.path = s;
    else return false;
  }
  return !a.path.empty();
}

const char* yn(bool b) { return b ? "yes" : "no"; }

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!parse_args(argc, argv, args)) {
    std::fprintf(stderr,
                 "usage: %s MESHFILE [--expect-area A] [--expect-volume V] [--expect-rel TOL]"
                 " [--expect-closed|--expect-open]\n",
                 argv[0]);
    return 2;
  }
  const double kTol = 1e-9;  // area, volume, AABB (relative to the diagonal), normals (rad)
  {
    std::ifstream probe(args.path, std::ios::binary);
    if (!probe) {
      std::printf("FAIL file      cannot open %s\nRESULT FAIL\n", args.path.c_str());
      return 1;
    }
  }
  const Fmt format = sniff(args.path);
  std::printf("mesh %s (%s), morphwatt %s\n", args.path.c_str(), fmt_name(format), mw_version());

  auto t0 = std::chrono::steady_clock::now();
  Mw mw;
  if (!load_morphwatt(args.path, mw)) {
    std::printf("FAIL load      morphwatt cannot load the file\nRESULT FAIL\n");
    return 3;
  }
  auto t1 = std::chrono::steady_clock::now();
  Peer om = read_openmesh(args.path, format);
  auto t2 = std::chrono::steady_clock::now();
  Peer cg = read_cgal(args.path);
  auto t3 = std::chrono::steady_clock::now();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  info("time", fmt("load: morphwatt %.1f ms, OpenMesh %.1f ms, CGAL %.1f ms", ms(t0, t1), ms(t1, t2), ms(t2, t3)));

  const MwValidation& v = mw.val;
  info("morphwatt", fmt("V %zu F %zu edges %zu boundary %zu non-manifold edges %zu vertices %zu repeated-index %zu "
                        "degenerate %zu inconsistent %zu components %zu euler %lld watertight %s manifold %s",
                        v.vertices, v.faces, v.edges, v.boundary_edges, v.non_manifold_edges,
                        v.non_manifold_vertices, v.repeated_index_faces, v.degenerate_faces, v.inconsistent_edges,
                        v.components, static_cast<long long>(v.euler_characteristic), yn(v.watertight),
                        yn(v.manifold)));
  check(om.loaded, "read", fmt("OpenMesh %s: %s", om.how.c_str(), om.loaded ? "ok" : "failed"));
  check(cg.loaded, "read", fmt("CGAL %s: %s", cg.how.c_str(), cg.loaded ? "ok" : "failed"));
  std::vector<Peer*> peers;
  if (om.loaded) peers.push_back(&om);
  if (cg.loaded) peers.push_back(&cg);

  // Binary STL: every coordinate must be a float32 value widened exactly.
  if (format == Fmt::StlBinary) {
    std::size_t not_f32 = 0;
    for (const P3& q : mw.soup.pts)
      for (double x : q)
        if (f32(x) != x) ++not_f32;
    check(not_f32 == 0, "stl-f32", fmt("%zu morphwatt coordinates are not float32 values (binary STL)", not_f32));
  }

  // ---- vertex and face counts
  const Welded wm = weld(mw.soup);
  const Welded wm32 = weld(mw.soup, true);
  check(wm.distinct == mw.soup.pts.size() && wm.unreferenced == 0, "weld",
        fmt("morphwatt: %zu vertices, %zu distinct positions, %zu unreferenced", mw.soup.pts.size(), wm.distinct,
            wm.unreferenced));
  for (Peer* p : peers) {
    Welded w = weld(p->soup);
    std::string d = fmt("morphwatt %zu | %s %zu (%zu read, %zu unreferenced dropped, welded by exact position)",
                        mw.soup.pts.size(), p->name.c_str(), w.distinct, p->soup.pts.size(), w.unreferenced);
    bool ok = w.distinct == mw.soup.pts.size();
    if (p->f32_coords && wm32.distinct != mw.soup.pts.size()) {
      d += fmt("; compared at float precision: morphwatt welded after rounding to float %zu", wm32.distinct);
      ok = w.distinct == wm32.distinct;
    }
    check(ok, "vertices", d);
  }
  std::vector<Alignment> aligns;
  for (Peer* p : peers) {
    Alignment al = align(mw.soup, p->soup, p->f32_coords);
    p->dropped_repeated = al.skipped_repeated;
    std::string d = fmt("morphwatt %zu | %s %zu", mw.soup.tris.size(), p->name.c_str(), p->soup.tris.size());
    bool ok = p->soup.tris.size() + al.skipped_repeated == mw.soup.tris.size();
    if (al.skipped_repeated)
      d += fmt(" (+%zu faces with a repeated corner its reader refuses)", al.skipped_repeated);
    if (p->readded)
      d += fmt("; OpenMesh re-added %zu refused faces with duplicated vertices%s", p->readded,
               p->soup.tris.size() > mw.soup.tris.size()
                   ? " (a refused polygon leaves part of its fan behind: an OpenMesh quirk, not undone here)"
                   : "");
    check(ok, "faces", d);
    check(al.mismatched == 0, "corners",
          fmt("%s: %zu faces matched corner for corner%s, %zu mismatched%s%s", p->name.c_str(), al.pairs.size(),
              p->f32_coords ? " (peer coordinates = float roundings of morphwatt's)" : " (exact positions)",
              al.mismatched, al.mismatched ? ", first: " : "", al.first_bad.c_str()));
    aligns.push_back(al);
  }

  // ---- closedness
  // OpenMesh: closed = no boundary halfedge. Two exceptions, both OpenMesh import
  // behaviour: a face it refused for a repeated corner means open (morphwatt's
  // rule: such a face has no edges, so the mesh is not watertight); and when its
  // importer re-added refused non-manifold faces on duplicated vertices, its
  // boundary is an artefact of that duplication (a bow-tie vertex gives boundary
  // though every edge has two faces), so OpenMesh then gives no verdict.
  {
    std::string d = fmt("morphwatt %s", yn(v.watertight));
    bool ok = true;
    int verdicts = 0;
    for (Peer* p : peers) {
      if (p == &om) {
        p->closed_known = true;
        if (p->dropped_repeated) {
          p->closed = false;
          p->closed_how += fmt(", refused %zu repeated-corner faces", p->dropped_repeated);
        } else if (p->readded) {
          p->closed_known = false;
          p->closed_how += fmt(", but %zu faces re-added on duplicated vertices: no verdict", p->readded);
        }
      }
      if (!p->closed_known) {
        d += fmt(" | %s n/a (%s)", p->name.c_str(), p->closed_how.c_str());
        continue;
      }
      ++verdicts;
      d += fmt(" | %s %s (%s)", p->name.c_str(), yn(p->closed), p->closed_how.c_str());
      ok = ok && p->closed == v.watertight;
    }
    if (verdicts == 0) d += " | no peer could judge";
    check(ok && verdicts > 0, "closed", d);
    if (args.expect_closed >= 0)
      check(v.watertight == (args.expect_closed == 1), "expect",
            fmt("expected %s, morphwatt says %s", args.expect_closed ? "closed" : "open",
                v.watertight ? "closed" : "open"));
  }

  // ---- area and volume (CGAL)
  const MwMeasures& s = mw.meas;
  if (cg.loaded && cg.has_area) {
    double r = rel_diff(s.area, cg.area);
    check(r <= kTol, "area",
          fmt("morphwatt %.17g | CGAL %.17g (%s), rel %.2g (tol %.0e)", s.area, cg.area, cg.area_how.c_str(), r, kTol));
  } else {
    check(false, "area", "CGAL could not read the mesh");
  }
  if (v.watertight && cg.has_volume) {
    double r = rel_diff(s.volume, cg.volume);
    check(r <= kTol,
          "volume", fmt("morphwatt %.17g | CGAL %.17g (PMP::volume), rel %.2g (tol %.0e)", s.volume, cg.volume, r, kTol));
  } else {
    skip("volume", fmt("not compared: morphwatt watertight %s, CGAL closed surface mesh %s%s (morphwatt says %.17g)",
                       yn(v.watertight), yn(cg.has_volume),
                       cg.loaded && !cg.closed_how.empty() && cg.closed_how.compare(0, 5, "soup:") == 0
                           ? " (CGAL: skipped, not a valid surface mesh)"
                           : "",
                       s.volume));
  }

  // ---- AABB
  {
    const double diag = s.diagonal;
    P3 lo = {s.aabb_min[0], s.aabb_min[1], s.aabb_min[2]}, hi = {s.aabb_max[0], s.aabb_max[1], s.aabb_max[2]};
    double own = norm(sub(hi, lo));
    double dd = std::fabs(own - diag);
    check(dd <= kTol * std::max(diag, 1e-300) && std::fabs(wm.lo[0] - lo[0]) + std::fabs(wm.hi[0] - hi[0]) +
                  std::fabs(wm.lo[1] - lo[1]) + std::fabs(wm.hi[1] - hi[1]) + std::fabs(wm.lo[2] - lo[2]) +
                  std::fabs(wm.hi[2] - hi[2]) <= kTol * diag,
          "aabb", fmt("morphwatt [%.9g %.9g %.9g] - [%.9g %.9g %.9g], diagonal %.17g (own vertices: box and diagonal "
                      "agree)", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], diag));
    for (Peer* p : peers) {
      Welded w = weld(p->soup);
      P3 elo = lo, ehi = hi;
      if (p->f32_coords) { elo = f32(lo); ehi = f32(hi); }
      double worst = 0.0;
      for (int k = 0; k < 3; ++k)
        worst = std::max({worst, std::fabs(w.lo[k] - elo[k]), std::fabs(w.hi[k] - ehi[k])});
      double pd = norm(sub(w.hi, w.lo));
      double rd = rel_diff(pd, norm(sub(ehi, elo)));
      check(worst <= kTol * diag && rd <= kTol, "aabb",
            fmt("%s: max corner deviation %.3g = %.2g x diagonal, diagonal rel %.2g (tol %.0e)%s", p->name.c_str(),
                worst, diag > 0 ? worst / diag : 0.0, rd, kTol,
                p->f32_coords ? " vs morphwatt's box rounded to float" : ""));
    }
  }

  // ---- face normals
  for (std::size_t k = 0; k < peers.size(); ++k) {
    double worst = 0.0;
    std::string line;
    bool ok = false;
    compare_normals(mw, *peers[k], aligns[k], kTol, worst, line, ok);
    check(ok, "normals", line);
  }

  // ---- expectations (analytic shapes)
  if (args.has_area) {
    double r = rel_diff(s.area, args.area);
    std::string d = fmt("expected %.17g | morphwatt %.17g rel %.2g", args.area, s.area, r);
    bool ok = r <= args.rel;
    if (cg.has_area) {
      double rc = rel_diff(cg.area, args.area);
      d += fmt(" | CGAL %.17g rel %.2g", cg.area, rc);
      ok = ok && rc <= args.rel;
    }
    check(ok, "exp-area", d + fmt(" (tol %.0e)", args.rel));
  }
  if (args.has_volume) {
    double r = rel_diff(s.volume, args.volume);
    std::string d = fmt("expected %.17g | morphwatt %.17g rel %.2g", args.volume, s.volume, r);
    bool ok = r <= args.rel;
    if (cg.has_volume) {
      double rc = rel_diff(cg.volume, args.volume);
      d += fmt(" | CGAL %.17g rel %.2g", cg.volume, rc);
      ok = ok && rc <= args.rel;
    }
    check(ok, "exp-vol", d + fmt(" (tol %.0e)", args.rel));
  }

  std::printf("RESULT %s: %d passed, %d failed, %d skipped\n", g_fail ? "FAIL" : "PASS", g_pass, g_fail, g_skip);
  return g_fail ? 1 : 0;
}
