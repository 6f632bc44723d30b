//! Contact detection and contact storage: a multi-level cell grid feeds Verlet neighbour
//! lists with a skin; contact history is carried across rebuilds by pair identity.

pub mod capsule;
pub mod eval;
pub mod grid;
pub mod narrow;
pub mod neighbours;
pub mod pairs;
pub mod resolve;

pub use pairs::{
    PairHistory, PairList, PairOut, PairSums, TaskColours, WallContacts, WallHistory, WallSlot,
    MAX_WALL_CONTACTS, NO_BOND, SPHERES_PER_TASK,
};
