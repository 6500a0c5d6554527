//! Handles and the region of interest: which vertices are fixed, which are moved
//! (and to where), which may move freely, and the JSON handle file of the CLI.
//!
//! Roles, checked once when a morpher is built:
//! - **fixed**: stays at its original position (always a hard constraint);
//! - **moved**: goes to a target given per solve (hard, or soft with a weight);
//! - **outside**: not in the ROI; stays at its original position;
//! - **free**: in the ROI, not a handle; solved for.
//!
//! A free vertex with no neighbour at all (unreferenced by any triangle) has no
//! shape to keep and stays where it is. Every other free vertex must be held: its
//! connected part of the free vertices must touch a fixed, moved or outside vertex
//! (or contain a soft handle); otherwise the morph is underdetermined and building
//! the morpher fails, naming a vertex of that part.

use crate::error::{Error, Result};
use crate::morph::weights::Adjacency;
use serde::Deserialize;

/// Which vertices are constrained. Indices are 0-based vertex indices of the
/// mesh the morpher is built from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Handles {
    /// Vertices held at their original positions (duplicates allowed).
    pub fixed: Vec<u32>,
    /// Vertices moved to the targets given to each solve, in this order (no
    /// duplicates, none of them fixed, all inside the ROI).
    pub moved: Vec<u32>,
    /// The region of interest; `None` is every vertex. Vertices outside it stay
    /// at their original positions.
    pub roi: Option<Vec<u32>>,
}

/// A handle file: `{"fixed":[i,...], "moved":[{"index":i,"position":[x,y,z]},...],
/// "roi":[...]}` (every key optional; `roi` absent means all vertices).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct HandleFile {
    #[serde(default)]
    fixed: Vec<u32>,
    #[serde(default)]
    moved: Vec<MovedEntry>,
    #[serde(default)]
    roi: Option<Vec<u32>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct MovedEntry {
    index: u32,
    position: [f64; 3],
}

impl Handles {
    /// Parse a handle file's JSON text into the handles and the moved vertices'
    /// targets (mm, in `moved` order). `source_name` names the file in errors.
    pub fn from_json(text: &str, source_name: &str) -> Result<(Handles, Vec<[f64; 3]>)> {
        let f: HandleFile = serde_json::from_str(text).map_err(|e| {
            Error::parse(
                source_name,
                crate::error::Location::Line(e.line()),
                format!("handle file: {e}"),
            )
        })?;
        let targets = f.moved.iter().map(|m| m.position).collect();
        let h = Handles {
            fixed: f.fixed,
            moved: f.moved.iter().map(|m| m.index).collect(),
            roi: f.roi,
        };
        Ok((h, targets))
    }
}

/// What a vertex does in the morph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    Free,
    Fixed,
    Moved,
    Outside,
}

/// Marker for "not an unknown".
pub(crate) const KNOWN: u32 = u32::MAX;

/// The checked roles and the numbering of the unknowns.
#[derive(Debug, Clone)]
pub(crate) struct Roles {
    pub role: Vec<Role>,
    /// Vertex → unknown index, or [`KNOWN`].
    pub unknown_of: Vec<u32>,
    /// Unknown index → vertex.
    pub unknowns: Vec<u32>,
    /// The moved vertices in target order.
    pub moved: Vec<u32>,
}

impl Roles {
    /// Check `h` against a mesh of `n` vertices with graph `adj`; `soft` moved
    /// vertices are unknowns (with a penalty), hard ones are known.
    pub fn new(h: &Handles, adj: &Adjacency, soft: bool) -> Result<Roles> {
        let n = adj.len();
        let check = |list: &[u32], name: &str| -> Result<()> {
            for (k, &v) in list.iter().enumerate() {
                if v as usize >= n {
                    return Err(Error::InvalidArgument(format!(
                        "{name}[{k}] = {v} is out of range: the mesh has {n} vertices"
                    )));
                }
            }
            Ok(())
        };
        check(&h.fixed, "fixed")?;
        check(&h.moved, "moved")?;
        if let Some(roi) = &h.roi {
            check(roi, "roi")?;
        }
        let mut role = vec![Role::Free; n];
        if let Some(roi) = &h.roi {
            role.iter_mut().for_each(|r| *r = Role::Outside);
            for &v in roi {
                role[v as usize] = Role::Free;
            }
        }
        for &v in &h.fixed {
            role[v as usize] = Role::Fixed;
        }
        let mut slot = vec![u32::MAX; n];
        for (k, &v) in h.moved.iter().enumerate() {
            let r = role[v as usize];
            if slot[v as usize] != u32::MAX {
                return Err(Error::InvalidArgument(format!(
                    "vertex {v} is moved twice (moved[{}] and moved[{k}])",
                    slot[v as usize]
                )));
            }
            match r {
                Role::Fixed => {
                    return Err(Error::InvalidArgument(format!(
                        "vertex {v} is both fixed and moved (moved[{k}])"
                    )))
                }
                Role::Outside => {
                    return Err(Error::InvalidArgument(format!(
                    "moved vertex {v} (moved[{k}]) is outside the ROI, where vertices stay fixed"
                )))
                }
                _ => {}
            }
            slot[v as usize] = k as u32;
            role[v as usize] = Role::Moved;
        }
        // Unknowns: free vertices with at least one neighbour, and soft handles.
        let mut unknown_of = vec![KNOWN; n];
        let mut unknowns = Vec::new();
        for v in 0..n {
            let is_unknown = match role[v] {
                Role::Free => !adj.row(v).is_empty(),
                Role::Moved => soft,
                _ => false,
            };
            if is_unknown {
                unknown_of[v] = unknowns.len() as u32;
                unknowns.push(v as u32);
            }
        }
        let roles = Roles {
            role,
            unknown_of,
            unknowns,
            moved: h.moved.clone(),
        };
        roles.check_held(adj, h)?;
        Ok(roles)
    }

    /// Every connected part of the unknowns must touch a known vertex or contain
    /// a soft handle.
    fn check_held(&self, adj: &Adjacency, h: &Handles) -> Result<()> {
        let nu = self.unknowns.len();
        let mut seen = vec![false; nu];
        let mut stack = Vec::new();
        for start in 0..nu {
            if seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let mut held = false;
            let mut size = 0usize;
            while let Some(u) = stack.pop() {
                size += 1;
                let v = self.unknowns[u] as usize;
                if self.role[v] == Role::Moved {
                    held = true;
                }
                for e in adj.row(v) {
                    let j = adj.nbr[e] as usize;
                    let uj = self.unknown_of[j];
                    if uj == KNOWN {
                        held = true;
                    } else if !seen[uj as usize] {
                        seen[uj as usize] = true;
                        stack.push(uj as usize);
                    }
                }
            }
            if !held {
                let v = self.unknowns[start];
                if h.fixed.is_empty() && h.moved.is_empty() && h.roi.is_none() {
                    return Err(Error::InvalidArgument(
                        "no fixed or moved vertex: the morph is underdetermined \
                         (the whole mesh could translate and rotate); fix at least one vertex"
                            .into(),
                    ));
                }
                return Err(Error::InvalidArgument(format!(
                    "vertex {v} and the {} other free vertices connected to it touch no \
                     fixed, moved or out-of-ROI vertex: their position is underdetermined; \
                     fix one of them or leave them out of the ROI",
                    size - 1
                )));
            }
        }
        Ok(())
    }

    /// The same roles with vertices renumbered (new i is old `perm[i]`): the
    /// unknowns are renumbered in the new vertex order, the moved list keeps its
    /// order.
    pub fn permuted(&self, perm: &[u32], inv: &[u32]) -> Roles {
        let role: Vec<Role> = perm.iter().map(|&o| self.role[o as usize]).collect();
        let mut unknown_of = vec![KNOWN; perm.len()];
        let mut unknowns = Vec::with_capacity(self.unknowns.len());
        for (i, &o) in perm.iter().enumerate() {
            if self.unknown_of[o as usize] != KNOWN {
                unknown_of[i] = unknowns.len() as u32;
                unknowns.push(i as u32);
            }
        }
        Roles {
            role,
            unknown_of,
            unknowns,
            moved: self.moved.iter().map(|&v| inv[v as usize]).collect(),
        }
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        self.unknowns.len()
    }
}
