//! Storage of sphere–sphere pairs and sphere–wall contacts (structure of arrays).

use crate::body::mesh::FeatureKey;
use crate::law::linear::LinearState;
use glam::DVec3;

/// `PairList::bond` value of a pair with no bond.
pub const NO_BOND: u32 = u32::MAX;

/// History a contact carries from step to step. A sphere pair needs no stored previous
/// normal: the leapfrog positions give it back exactly enough, x(n−1) = x(n) − v(n−½)Δt
/// (to round-off), which keeps the history at 40 bytes — the pair loop is memory-bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairHistory {
    pub linear: LinearState,
    /// Active in the previous step (for the activation correction).
    pub active: bool,
}

/// One sphere–wall contact's history: a wall's previous pose is not kept, so its normal is.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallSlot {
    pub history: PairHistory,
    /// Contact normal of the previous step (for carrying the shear force).
    pub normal_prev: DVec3,
}

/// What a contact contributes this step: force on end 2 and the torques on both ends.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairOut {
    pub force2: DVec3,
    pub torque1: DVec3,
    pub torque2: DVec3,
}

/// Sphere–sphere neighbour pairs; end 1 is the sphere with the lower stable id.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct PairList {
    pub end1: Vec<u32>,
    pub end2: Vec<u32>,
    /// Model index of the material pair (chosen once, when the pair is made).
    pub model: Vec<u16>,
    /// Index into the bond list or `NO_BOND`.
    pub bond: Vec<u32>,
    pub history: Vec<PairHistory>,
    #[serde(skip)]
    pub out: Vec<PairOut>,
}

impl PairList {
    pub fn len(&self) -> usize {
        self.end1.len()
    }

    pub fn is_empty(&self) -> bool {
        self.end1.is_empty()
    }

    pub(crate) fn clear(&mut self) {
        self.end1.clear();
        self.end2.clear();
        self.model.clear();
        self.bond.clear();
        self.history.clear();
        self.out.clear();
    }
}

/// Most simultaneous contacts of one sphere with one wall (a mesh's concave corner: 3).
pub const MAX_WALL_CONTACTS: usize = 3;

/// History of one sphere's contacts with one wall: one slot for planes and rectangles,
/// up to `MAX_WALL_CONTACTS` for meshes, each with the mesh feature it sits on.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallHistory {
    pub count: u8,
    pub keys: [FeatureKey; MAX_WALL_CONTACTS],
    pub slots: [WallSlot; MAX_WALL_CONTACTS],
}

impl WallHistory {
    pub fn active(&self) -> &[WallSlot] {
        &self.slots[..self.count as usize]
    }
}

/// Sphere–wall entries, grouped by sphere slot (`start[s]..start[s+1]`). For a mesh, an
/// entry lists the triangles near the sphere (`tri_start[e]..tri_start[e+1]` in `tris`).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct WallContacts {
    pub sphere: Vec<u32>,
    pub wall: Vec<u16>,
    pub model: Vec<u16>,
    pub history: Vec<WallHistory>,
    /// `force2`: force on the wall; `torque1`: torque on the sphere; `torque2`: moment on
    /// the wall about its centre of rotation.
    #[serde(skip)]
    pub out: Vec<PairOut>,
    pub start: Vec<u32>,
    pub tri_start: Vec<u32>,
    pub tris: Vec<u32>,
}

impl WallContacts {
    pub fn len(&self) -> usize {
        self.sphere.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sphere.is_empty()
    }

    /// Number of active sphere–wall contacts (mesh features counted one by one).
    pub fn active_count(&self) -> usize {
        self.history.iter().map(|h| h.count as usize).sum()
    }

    pub(crate) fn clear(&mut self) {
        self.sphere.clear();
        self.wall.clear();
        self.model.clear();
        self.history.clear();
        self.out.clear();
        self.start.clear();
        self.tri_start.clear();
        self.tris.clear();
    }
}
