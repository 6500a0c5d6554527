//! Mesh validation: the invariants every [`Mesh`](super::Mesh) holds, and a
//! topology report (closed, edge- and vertex-manifold, consistently and outwardly
//! oriented, bodies, Euler characteristic).
//!
//! Method: a vertex-to-face incidence table (compressed rows, 4 bytes per face
//! corner), then one independent pass per vertex `v`, in parallel:
//! * every edge `(v, u)` with `u > v` is counted once: the faces around `v` that
//!   contain `u` are its uses. One use is a boundary edge, more than two a
//!   non-manifold edge; two uses in the same direction (both `v -> u`) an
//!   orientation flip.
//! * the link of `v` (the edges opposite `v` in its faces) must be one connected
//!   path or cycle; more than one piece makes `v` a non-manifold ("bow-tie") vertex.
//!
//! Time O(F) plus a sort of each vertex's few neighbours; memory about 16 bytes per
//! face beyond the mesh, so a 1.6M-face mesh validates in well under a second.

use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};

/// Check a mesh's invariants: finite coordinates, indices in range, vertex count
/// within [`MAX_VERTICES`](super::MAX_VERTICES). Returns the first violation.
pub fn check_invariants(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<()> {
    if positions.len() > super::MAX_VERTICES {
        return Err(Error::InvalidMesh(format!(
            "{} vertices exceed the limit of {}",
            positions.len(),
            super::MAX_VERTICES
        )));
    }
    if let Some((vertex, value)) = positions
        .iter()
        .enumerate()
        .find_map(|(i, p)| p.iter().find(|x| !x.is_finite()).map(|&x| (i, x)))
    {
        return Err(Error::NonFinite { vertex, value });
    }
    let n = positions.len();
    if let Some((face, index)) = faces
        .iter()
        .enumerate()
        .find_map(|(i, f)| f.iter().find(|&&j| j as usize >= n).map(|&j| (i, j)))
    {
        return Err(Error::IndexOutOfRange {
            face,
            index: index as u64,
            vertex_count: n,
        });
    }
    Ok(())
}

/// The validation report. Counts are exact; the booleans summarise them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Validation {
    /// Vertices in the mesh.
    pub vertices: usize,
    /// Triangles in the mesh.
    pub faces: usize,
    /// Vertices with a NaN or infinite coordinate (0 for any [`Mesh`](super::Mesh)).
    pub non_finite_vertices: usize,
    /// Face indices that point past the vertex array (0 for any `Mesh`).
    pub out_of_range_indices: usize,
    /// Faces with a repeated vertex index (left out of the edge analysis).
    pub repeated_index_faces: usize,
    /// Faces of zero area (repeated index, or collinear corners: twice the area
    /// below 1e-14 times the longest edge squared).
    pub degenerate_faces: usize,
    /// Vertices no proper face (three distinct indices) uses.
    pub unreferenced_vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by one face (the mesh is open there).
    pub boundary_edges: usize,
    /// Edges used by three or more faces.
    pub non_manifold_edges: usize,
    /// Vertices whose faces form more than one fan (bow-ties).
    pub non_manifold_vertices: usize,
    /// Two-face edges that both faces traverse in the same direction.
    pub inconsistent_edges: usize,
    /// Connected pieces (faces linked through shared vertices).
    pub components: usize,
    /// V - E + F over the used vertices (2 for a sphere, 0 for a torus).
    pub euler_characteristic: i64,
    /// Signed volume (file units cubed); negative for an inward-facing closed mesh.
    pub signed_volume: f64,
    /// Every edge has exactly two faces (no boundary, nothing non-manifold).
    pub watertight: bool,
    /// No non-manifold edge or vertex.
    pub manifold: bool,
    /// Neighbouring faces agree on orientation (no inconsistent edge).
    pub consistently_oriented: bool,
    /// Closed, consistent, and the volume is negative: normals point inward.
    pub inward: bool,
}

impl Validation {
    /// `self` when its signed volume is finite; [`Error::InvalidMesh`] when
    /// it overflowed (coordinates beyond about 1e102).
    pub fn checked(&self) -> Result<&Validation> {
        if self.non_finite_vertices == 0 && !self.signed_volume.is_finite() {
            return Err(Error::InvalidMesh(format!(
                "the mesh's signed volume overflows ({}): its coordinates are too large to measure in f64",
                self.signed_volume
            )));
        }
        Ok(self)
    }

    /// One line per problem found, in plain words; empty for a clean closed mesh.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut add = |n: usize, what: &str| {
            if n > 0 {
                out.push(format!("{n} {what}"));
            }
        };
        add(
            self.non_finite_vertices,
            "vertices with non-finite coordinates",
        );
        add(self.out_of_range_indices, "face indices out of range");
        add(self.degenerate_faces, "degenerate (zero-area) faces");
        add(self.boundary_edges, "boundary edges (the mesh is open)");
        add(
            self.non_manifold_edges,
            "non-manifold edges (three or more faces)",
        );
        add(self.non_manifold_vertices, "non-manifold vertices");
        add(
            self.inconsistent_edges,
            "edges with inconsistent orientation",
        );
        if self.faces == 0 {
            out.push("no faces".into());
        }
        if self.inward {
            out.push("faces point inward (negative volume)".into());
        }
        out
    }
}

/// Is face `f` a triangle of three distinct vertices?
#[inline]
fn proper(f: &[u32; 3]) -> bool {
    f[0] != f[1] && f[1] != f[2] && f[0] != f[2]
}

/// Zero area relative to the face's size.
#[inline]
pub(crate) fn zero_area(p: &[[f64; 3]], f: &[u32; 3]) -> bool {
    if !proper(f) {
        return true;
    }
    let a = p[f[0] as usize];
    let b = p[f[1] as usize];
    let c = p[f[2] as usize];
    let e = |u: [f64; 3], v: [f64; 3]| [v[0] - u[0], v[1] - u[1], v[2] - u[2]];
    let (ab, ac, bc) = (e(a, b), e(a, c), e(b, c));
    let cr = [
        ab[1] * ac[2] - ab[2] * ac[1],
        ab[2] * ac[0] - ab[0] * ac[2],
        ab[0] * ac[1] - ab[1] * ac[0],
    ];
    let n2 = |v: [f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let longest = n2(ab).max(n2(ac)).max(n2(bc));
    n2(cr).sqrt() <= 1e-14 * longest
}

#[derive(Default, Clone, Copy)]
struct Counts {
    edges: usize,
    boundary: usize,
    non_manifold: usize,
    inconsistent: usize,
    bad_vertices: usize,
    unreferenced: usize,
}

impl std::ops::Add for Counts {
    type Output = Counts;
    fn add(self, o: Counts) -> Counts {
        Counts {
            edges: self.edges + o.edges,
            boundary: self.boundary + o.boundary,
            non_manifold: self.non_manifold + o.non_manifold,
            inconsistent: self.inconsistent + o.inconsistent,
            bad_vertices: self.bad_vertices + o.bad_vertices,
            unreferenced: self.unreferenced + o.unreferenced,
        }
    }
}

/// Vertex -> incident proper faces, as compressed rows.
struct Incidence {
    start: Vec<u32>,
    faces: Vec<u32>,
}

impl Incidence {
    fn build(nv: usize, faces: &[[u32; 3]]) -> Incidence {
        let mut start = vec![0u32; nv + 1];
        for f in faces.iter().filter(|f| proper(f)) {
            for &v in f {
                start[v as usize + 1] += 1;
            }
        }
        for i in 0..nv {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut inc = vec![0u32; start[nv] as usize];
        for (fi, f) in faces.iter().enumerate() {
            if proper(f) {
                for &v in f {
                    let slot = &mut fill[v as usize];
                    inc[*slot as usize] = fi as u32;
                    *slot += 1;
                }
            }
        }
        Incidence { start, faces: inc }
    }

    fn of(&self, v: usize) -> &[u32] {
        &self.faces[self.start[v] as usize..self.start[v + 1] as usize]
    }
}

/// Per-thread scratch for one vertex's neighbourhood.
#[derive(Default)]
struct Scratch {
    /// (neighbour, +1 for v->u, -1 for u->v)
    uses: Vec<(u32, i8)>,
    /// link edges (prev, next) for the fan check
    link: Vec<(u32, u32)>,
    nodes: Vec<u32>,
    parent: Vec<u32>,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

fn vertex_pass(v: usize, inc: &Incidence, faces: &[[u32; 3]], s: &mut Scratch) -> Counts {
    let fs = inc.of(v);
    let mut c = Counts::default();
    if fs.is_empty() {
        c.unreferenced = 1;
        return c;
    }
    s.uses.clear();
    s.link.clear();
    let vv = v as u32;
    for &fi in fs {
        let f = faces[fi as usize];
        let k = if f[0] == vv {
            0
        } else if f[1] == vv {
            1
        } else {
            2
        };
        let next = f[(k + 1) % 3];
        let prev = f[(k + 2) % 3];
        s.uses.push((next, 1));
        s.uses.push((prev, -1));
        s.link.push((prev, next));
    }
    // Edges (v, u), u > v, counted here once.
    s.uses.sort_unstable_by_key(|&(u, _)| u);
    let mut i = 0;
    while i < s.uses.len() {
        let u = s.uses[i].0;
        let mut j = i;
        let mut dir = 0i32;
        while j < s.uses.len() && s.uses[j].0 == u {
            dir += s.uses[j].1 as i32;
            j += 1;
        }
        if u > vv {
            c.edges += 1;
            match j - i {
                1 => c.boundary += 1,
                2 => {
                    if dir != 0 {
                        c.inconsistent += 1
                    }
                }
                _ => c.non_manifold += 1,
            }
        }
        i = j;
    }
    // The link: neighbours joined by each face's opposite edge; one piece = a fan.
    s.nodes.clear();
    s.nodes.extend(s.uses.iter().map(|&(u, _)| u));
    s.nodes.dedup();
    s.parent.clear();
    s.parent.extend(0..s.nodes.len() as u32);
    let mut pieces = s.nodes.len();
    for &(a, b) in &s.link {
        let ia = s.nodes.binary_search(&a).expect("neighbour listed") as u32;
        let ib = s.nodes.binary_search(&b).expect("neighbour listed") as u32;
        let (ra, rb) = (find(&mut s.parent, ia), find(&mut s.parent, ib));
        if ra != rb {
            s.parent[ra as usize] = rb;
            pieces -= 1;
        }
    }
    if pieces > 1 {
        c.bad_vertices = 1;
    }
    c
}

/// Count connected pieces: union-find over vertices joined by faces, counting
/// only roots of used vertices.
fn components(nv: usize, faces: &[[u32; 3]]) -> usize {
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    let mut used = vec![false; nv];
    for f in faces {
        for &v in f {
            used[v as usize] = true;
        }
        let r0 = find(&mut parent, f[0]);
        for &v in &f[1..] {
            let r = find(&mut parent, v);
            if r != r0 {
                parent[r as usize] = r0;
            }
        }
        // keep r0 a root: later finds go through it
    }
    (0..nv)
        .filter(|&v| used[v] && find(&mut parent, v as u32) == v as u32)
        .count()
}

/// The topology report of any indexed triangle list (indices may be out of
/// range and coordinates non-finite: those are counted, and the topology pass
/// runs over the faces that are usable).
pub fn validate(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Validation {
    let nv = positions.len();
    let non_finite_vertices = positions
        .par_iter()
        .filter(|p| p.iter().any(|x| !x.is_finite()))
        .count();
    let out_of_range_indices: usize = faces
        .par_iter()
        .map(|f| f.iter().filter(|&&i| i as usize >= nv).count())
        .sum();
    // With bad indices, run the topology over the in-range faces only.
    let owned;
    let faces: &[[u32; 3]] = if out_of_range_indices > 0 {
        owned = faces
            .iter()
            .copied()
            .filter(|f| f.iter().all(|&i| (i as usize) < nv))
            .collect::<Vec<_>>();
        &owned
    } else {
        faces
    };
    let repeated_index_faces = faces.par_iter().filter(|f| !proper(f)).count();
    let degenerate_faces = faces.par_iter().filter(|f| zero_area(positions, f)).count();
    let inc = Incidence::build(nv, faces);
    let counts = (0..nv)
        .into_par_iter()
        .map_init(Scratch::default, |s, v| vertex_pass(v, &inc, faces, s))
        .reduce(Counts::default, |a, b| a + b);
    drop(inc);
    let components = components(nv, faces);
    let used = nv - counts.unreferenced;
    let proper_faces = faces.len() - repeated_index_faces;
    let euler_characteristic = used as i64 - counts.edges as i64 + proper_faces as i64;
    let signed_volume = if non_finite_vertices == 0 {
        super::measure::signed_volume(positions, faces)
    } else {
        f64::NAN
    };
    let watertight = !faces.is_empty()
        && counts.boundary == 0
        && counts.non_manifold == 0
        && repeated_index_faces == 0
        && out_of_range_indices == 0;
    let manifold = counts.non_manifold == 0 && counts.bad_vertices == 0;
    let consistently_oriented = counts.inconsistent == 0;
    Validation {
        vertices: nv,
        faces: faces.len(),
        non_finite_vertices,
        out_of_range_indices,
        repeated_index_faces,
        degenerate_faces,
        unreferenced_vertices: counts.unreferenced,
        edges: counts.edges,
        boundary_edges: counts.boundary,
        non_manifold_edges: counts.non_manifold,
        non_manifold_vertices: counts.bad_vertices,
        inconsistent_edges: counts.inconsistent,
        components,
        euler_characteristic,
        signed_volume,
        watertight,
        manifold,
        consistently_oriented,
        inward: watertight && consistently_oriented && signed_volume < 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate;

    #[test]
    fn tetrahedron_is_clean_and_flipping_one_face_is_caught() {
        let (p, mut f) = generate::tetrahedron();
        let v = validate(&p, &f);
        assert!(v.watertight && v.manifold && v.consistently_oriented && !v.inward);
        assert_eq!((v.edges, v.euler_characteristic, v.components), (6, 2, 1));
        f[0].swap(1, 2);
        let v = validate(&p, &f);
        assert_eq!(v.inconsistent_edges, 3);
        assert!(!v.consistently_oriented);
    }

    #[test]
    fn all_faces_flipped_is_inward() {
        let (p, mut f) = generate::tetrahedron();
        for t in &mut f {
            t.swap(1, 2);
        }
        let v = validate(&p, &f);
        assert!(v.watertight && v.consistently_oriented && v.inward);
        assert!(v.signed_volume < 0.0);
    }

    #[test]
    fn open_patch_boundary_and_bowtie() {
        // Two triangles sharing only vertex 0: a bow-tie.
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        let f = vec![[0, 1, 2], [0, 3, 4]];
        let v = validate(&p, &f);
        assert_eq!(v.boundary_edges, 6);
        assert_eq!(v.non_manifold_vertices, 1);
        assert!(!v.watertight && !v.manifold);
        assert_eq!(v.components, 1);
    }

    #[test]
    fn three_faces_on_an_edge_is_non_manifold() {
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let f = vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]];
        let v = validate(&p, &f);
        assert_eq!(v.non_manifold_edges, 1);
        assert!(!v.manifold);
    }

    #[test]
    fn raw_report_counts_bad_indices_and_nan() {
        let p = vec![[0.0, 0.0, 0.0], [1.0, f64::NAN, 0.0], [0.0, 1.0, 0.0]];
        let f = vec![[0, 1, 2], [0, 1, 7], [0, 0, 2]];
        let v = validate(&p, &f);
        assert_eq!(v.non_finite_vertices, 1);
        assert_eq!(v.out_of_range_indices, 1);
        assert_eq!(v.repeated_index_faces, 1);
        assert!(v.degenerate_faces >= 1);
        assert!(!v.watertight);
    }
}
