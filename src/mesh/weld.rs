//! Welding: vertices at exactly the same position become one vertex.
//!
//! "Exactly" means bit-equal after mapping `-0.0` to `+0.0` (so the two zeros,
//! which compare equal, weld). No tolerance is applied: two vertices 1e-15 apart
//! stay apart, as in OpenMesh's STL reader and trimesh's `merge_vertices` with
//! digits at full precision.
//!
//! The table stores only `u32` vertex indices and compares positions through the
//! vertex array, so its memory is about 5 bytes per distinct vertex on top of the
//! positions themselves (important for million-face STL files).

use hashbrown::HashTable;
use std::hash::{BuildHasher, Hasher};

type State = hashbrown::DefaultHashBuilder;

#[inline]
fn canon(p: [f64; 3]) -> [u64; 3] {
    // x + 0.0 maps -0.0 to +0.0 and leaves every other value (NaN included) alone.
    [
        (p[0] + 0.0).to_bits(),
        (p[1] + 0.0).to_bits(),
        (p[2] + 0.0).to_bits(),
    ]
}

#[inline]
fn hash_of(state: &State, key: [u64; 3]) -> u64 {
    let mut h = state.build_hasher();
    h.write_u64(key[0]);
    h.write_u64(key[1]);
    h.write_u64(key[2]);
    h.finish()
}

/// Incremental welder: feed positions, get indices into the welded positions
/// ([`Welder::into_positions`]).
pub struct Welder {
    positions: Vec<[f64; 3]>,
    table: HashTable<u32>,
    state: State,
}

impl Welder {
    /// A welder expecting about `expected_vertices` distinct positions.
    pub fn with_capacity(expected_vertices: usize) -> Self {
        Welder {
            positions: Vec::with_capacity(expected_vertices),
            table: HashTable::with_capacity(expected_vertices),
            state: State::default(),
        }
    }

    /// The index of position `p`, adding it if it is new.
    #[inline]
    pub fn insert(&mut self, p: [f64; 3]) -> u32 {
        let key = canon(p);
        let hash = hash_of(&self.state, key);
        let positions = &mut self.positions;
        let state = &self.state;
        let entry = self.table.entry(
            hash,
            |&i| canon(positions[i as usize]) == key,
            |&i| hash_of(state, canon(positions[i as usize])),
        );
        match entry {
            hashbrown::hash_table::Entry::Occupied(o) => *o.get(),
            hashbrown::hash_table::Entry::Vacant(v) => {
                let i = positions.len() as u32;
                positions.push(p);
                v.insert(i);
                i
            }
        }
    }

    /// Number of distinct positions so far.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when nothing has been inserted.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The distinct positions, in first-seen order.
    pub fn into_positions(self) -> Vec<[f64; 3]> {
        self.positions
    }
}

/// Weld an indexed mesh: returns new positions and faces. Vertices keep their
/// order (a welded vertex sits where its first copy was); vertices no face
/// refers to are dropped.
pub fn weld_indexed(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut used = vec![false; positions.len()];
    for f in faces {
        for &i in f {
            used[i as usize] = true;
        }
    }
    let mut welder = Welder::with_capacity(positions.len());
    let remap: Vec<u32> = positions
        .iter()
        .zip(&used)
        .map(|(p, &u)| if u { welder.insert(*p) } else { u32::MAX })
        .collect();
    let out = faces
        .iter()
        .map(|f| {
            [
                remap[f[0] as usize],
                remap[f[1] as usize],
                remap[f[2] as usize],
            ]
        })
        .collect();
    let mut pos = welder.into_positions();
    pos.shrink_to_fit();
    (pos, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeros_of_both_signs_weld_and_near_points_do_not() {
        let mut w = Welder::with_capacity(4);
        let a = w.insert([0.0, 1.0, 2.0]);
        let b = w.insert([-0.0, 1.0, 2.0]);
        let c = w.insert([0.0, 1.0, 2.0 + 1e-15]);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(w.len(), 2);
    }

    #[test]
    fn weld_indexed_drops_unreferenced_and_merges_duplicates() {
        let p = [
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [9.0, 9.0, 9.0],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
        ];
        let f = [[3, 1, 0], [0, 4, 3]];
        let (q, g) = weld_indexed(&p, &f);
        // Order of first copies kept: (0,1,0), (1,0,0), (0,0,0).
        assert_eq!(q, vec![[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        assert_eq!(g, vec![[2, 1, 0], [0, 1, 2]]);
    }
}
