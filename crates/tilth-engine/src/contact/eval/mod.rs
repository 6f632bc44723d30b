//! The per-step loops over each contact list: narrow phase (`contact/narrow`) → shared
//! step (`contact/resolve.rs`) → the contact's own output slot. Each loop runs in
//! parallel without races (a contact writes only its slot); bodies gather in
//! `motion/gather.rs`. Kernels take the lists and bodies they need, not the world.

pub mod capsules;
pub mod sphere_pairs;
pub mod sphere_walls;
