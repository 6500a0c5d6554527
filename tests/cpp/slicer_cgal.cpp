// slicer_cgal.cpp: morphwatt's slicer (mw_slice, C ABI) against CGAL 5.5's
// Polygon_mesh_slicer, layer by layer (one translation unit, C++17).
//
//   slicer_cgal MESHFILE LAYERS [--rel 1e-9]
//
// The mesh is loaded once by morphwatt (mw_mesh_load: exact-position weld) and
// the same welded vertices and triangles are handed to a CGAL Surface_mesh, so
// both slicers see one surface. morphwatt slices it at uniform height
// d = (zmax - zmin) / LAYERS (planes at mid-layer); CGAL slices it at exactly
// the z of every morphwatt layer. Per layer:
//   * loops: morphwatt's closed loops == CGAL's closed polylines (first point
//     == last), and morphwatt reports no open chain where CGAL has none;
//   * areas: the multiset of |area| of the loops (shoelace in xy) must agree:
//     both sorted, pairwise |a - b| <= rel * max(|a|, |b|) + 1e-15 diag^2 (an
//     absolute floor for slivers);
//   * signed total: morphwatt's layer area (outer loops CCW, holes CW: Eq 31)
//     == the even-odd area of CGAL's loops, i.e. the sum of |area| signed by the
//     parity of how many other loops contain a probe point of each loop.
// Prints one FAIL line per disagreeing layer and a RESULT line; exit 1 on any
// failure, 2 on usage errors, 3 when morphwatt cannot load or slice.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_slicer.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "morphwatt.h"

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef CGAL::Surface_mesh<K::Point_3> Mesh;
typedef std::vector<K::Point_3> Polyline;
typedef std::vector<std::array<double, 2>> Ring;

static double shoelace(const Ring& r) {
  double s = 0;
  for (size_t i = 1; i + 1 < r.size(); ++i)
    s += (r[i][0] - r[0][0]) * (r[i + 1][1] - r[0][1]) - (r[i + 1][0] - r[0][0]) * (r[i][1] - r[0][1]);
  return 0.5 * s;
}

static bool inside(const Ring& r, double x, double y) {
  bool in = false;
  for (size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) {
    const auto &a = r[i], &b = r[j];
    if ((a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1])) in = !in;
  }
  return in;
}

// A point just inside ring r's area near the midpoint of its first edge.
static std::array<double, 2> probe(const Ring& r, double area) {
  const auto &a = r[0], &b = r[1 % r.size()];
  double dx = b[0] - a[0], dy = b[1] - a[1], len = std::max(std::hypot(dx, dy), 1e-300);
  double s = (area >= 0 ? 1.0 : -1.0) * 1e-7 * len;
  return {0.5 * (a[0] + b[0]) - s * dy / len, 0.5 * (a[1] + b[1]) + s * dx / len};
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MESHFILE LAYERS [--rel 1e-9]\n", argv[0]);
    return 2;
  }
  const int layers_wanted = std::atoi(argv[2]);
  double rel = 1e-9;
  for (int i = 3; i + 1 < argc; i += 2)
    if (!std::strcmp(argv[i], "--rel")) rel = std::atof(argv[i + 1]);
  if (layers_wanted < 1) {
    std::fprintf(stderr, "LAYERS must be >= 1\n");
    return 2;
  }

  MwMesh* mw = nullptr;
  if (mw_mesh_load(argv[1], 0, &mw) != MW_OK) {
    std::fprintf(stderr, "morphwatt: %s\n", mw_last_error());
    return 3;
  }
  size_t nv = 0, nf = 0;
  if (mw_mesh_vertex_count(mw, &nv) != MW_OK || mw_mesh_face_count(mw, &nf) != MW_OK) return 3;
  std::vector<double> xyz(3 * nv);
  std::vector<uint32_t> tri(3 * nf);
  if (mw_mesh_copy_vertices(mw, xyz.data(), xyz.size(), nullptr) != MW_OK ||
      mw_mesh_copy_faces(mw, tri.data(), tri.size(), nullptr) != MW_OK) {
    std::fprintf(stderr, "morphwatt: %s\n", mw_last_error());
    return 3;
  }
  double zmin = 1e300, zmax = -1e300, diag2 = 0;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (size_t i = 0; i < nv; ++i)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], xyz[3 * i + a]);
      hi[a] = std::max(hi[a], xyz[3 * i + a]);
    }
  zmin = lo[2];
  zmax = hi[2];
  for (int a = 0; a < 3; ++a) diag2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);

  MwSliceSettings st;
  std::memset(&st, 0, sizeof st);
  st.heights = MW_HEIGHTS_UNIFORM;
  st.layer_height = (zmax - zmin) / layers_wanted;
  MwSlices* sl = nullptr;
  MwSlicesSummary sum;
  if (mw_slice(mw, &st, &sl) != MW_OK || mw_slices_summary(sl, &sum) != MW_OK) {
    std::fprintf(stderr, "morphwatt slice: %s\n", mw_last_error());
    return 3;
  }

  Mesh m;
  std::vector<Mesh::Vertex_index> vi(nv);
  for (size_t i = 0; i < nv; ++i) vi[i] = m.add_vertex(K::Point_3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]));
  for (size_t f = 0; f < nf; ++f)
    if (m.add_face(vi[tri[3 * f]], vi[tri[3 * f + 1]], vi[tri[3 * f + 2]]) == Mesh::null_face()) {
      std::fprintf(stderr, "CGAL refused face %zu (non-manifold input): not a slicer test mesh\n", f);
      return 2;
    }
  CGAL::Polygon_mesh_slicer<Mesh, K> slicer(m);

  size_t failures = 0, loops_total = 0;
  double worst = 0;
  std::vector<Polyline> polylines;
  for (size_t k = 0; k < sum.layers; ++k) {
    MwLayerInfo li;
    if (mw_slices_layer(sl, k, &li) != MW_OK) return 3;
    polylines.clear();
    slicer(K::Plane_3(0, 0, 1, -li.z), std::back_inserter(polylines));
    std::vector<Ring> rings;
    size_t cgal_open = 0;
    for (const auto& p : polylines) {
      if (p.size() < 2 || p.front() != p.back()) {
        ++cgal_open;
        continue;
      }
      Ring r;
      for (size_t i = 0; i + 1 < p.size(); ++i) r.push_back({p[i].x(), p[i].y()});
      rings.push_back(r);
    }
    std::vector<double> a_cgal, a_mw;
    double cgal_signed = 0;
    for (size_t i = 0; i < rings.size(); ++i) {
      double a = shoelace(rings[i]);
      a_cgal.push_back(std::fabs(a));
      auto q = probe(rings[i], a);
      size_t depth = 0;
      for (size_t j = 0; j < rings.size(); ++j)
        if (j != i && inside(rings[j], q[0], q[1])) ++depth;
      cgal_signed += (depth % 2 ? -1.0 : 1.0) * std::fabs(a);
    }
    for (size_t i = 0; i < li.loops; ++i) {
      MwLoopInfo info;
      double dummy;
      size_t needed = 0;
      MwStatus q = mw_slices_loop(sl, k, i, &info, &dummy, 0, &needed);
      if (q != MW_OK && q != MW_ERR_BUFFER_TOO_SMALL) return 3;
      std::vector<double> pts(needed);
      if (mw_slices_loop(sl, k, i, &info, pts.data(), pts.size(), nullptr) != MW_OK) return 3;
      a_mw.push_back(std::fabs(info.area));
    }
    loops_total += li.loops;
    bool ok = a_mw.size() == a_cgal.size() && (li.open_chains == 0) == (cgal_open == 0);
    std::sort(a_mw.begin(), a_mw.end());
    std::sort(a_cgal.begin(), a_cgal.end());
    if (ok)
      for (size_t i = 0; i < a_mw.size(); ++i) {
        double d = std::fabs(a_mw[i] - a_cgal[i]), tol = rel * std::max(a_mw[i], a_cgal[i]) + 1e-15 * diag2;
        worst = std::max(worst, d / std::max(std::max(a_mw[i], a_cgal[i]), 1e-300));
        if (d > tol) ok = false;
      }
    double dt = std::fabs(li.area - cgal_signed);
    if (dt > rel * std::max(std::fabs(cgal_signed), 1e-300) + 1e-15 * diag2 * (double)std::max<size_t>(1, li.loops))
      ok = false;
    if (!ok) {
      ++failures;
      std::printf("FAIL layer %zu z=%.17g: morphwatt %zu loops (%zu open) area %.17g; CGAL %zu closed (%zu open) "
                  "even-odd area %.17g\n",
                  k, li.z, (size_t)li.loops, (size_t)li.open_chains, li.area, rings.size(), cgal_open,
                  cgal_signed);
    }
  }
  std::printf("RESULT %s %s: %zu layers, %zu loops, worst relative |area| difference %.3g (tolerance %.1g), %zu "
              "layers failed\n",
              failures ? "FAIL" : "PASS", argv[1], (size_t)sum.layers, loops_total, worst, rel, failures);
  mw_slices_free(sl);
  mw_mesh_free(mw);
  return failures ? 1 : 0;
}
