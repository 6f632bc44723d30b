//! The one hash of tilth, FNV-1a 64 (the state hash, the saved-bin content key, study
//! case keys, checkpoint checksums), and `state_hash`: one number for the whole final
//! state, so anyone can check determinism (thread counts, restarts) from outside.

use crate::bonds::BondStatus;
use crate::world::World;

const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x100_0000_01b3;

/// FNV-1a 64 of `bytes` (the values written in manifests and bin names rest on it: never
/// change it).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(bytes);
    h.finish()
}

/// Incremental FNV-1a 64: `bytes` fed in pieces hash as if fed at once.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(OFFSET_BASIS)
    }
}

impl Fnv1a {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(PRIME);
        }
    }

    /// A 64-bit word, as its little-endian bytes.
    pub fn word(&mut self, w: u64) {
        self.bytes(&w.to_le_bytes());
    }

    pub fn finish(self) -> u64 {
        self.0
    }

    fn f(&mut self, x: f64) {
        self.word(x.to_bits());
    }

    fn v(&mut self, v: glam::DVec3) {
        self.f(v.x);
        self.f(v.y);
        self.f(v.z);
    }
}

impl World {
    /// Hash of all sphere positions, velocities and spins (in stable-id order), of every
    /// capsule's pose, velocity and angular momentum, every active contact's linear force
    /// and every bond's state and load (in id-pair order), and the time.
    pub fn state_hash(&self) -> u64 {
        let s = &self.spheres;
        let mut h = Fnv1a::new();
        h.f(self.time);
        let mut order: Vec<usize> = (0..s.len()).collect();
        order.sort_unstable_by_key(|&k| s.id[k]);
        for &k in &order {
            h.word(s.id[k] as u64);
            h.v(s.position[k]);
            h.v(s.velocity[k]);
            h.v(s.spin[k]);
        }
        let key = |a: u32, b: u32| (s.id[a as usize] as u64) << 32 | s.id[b as usize] as u64;
        let p = &self.pairs;
        let mut contacts: Vec<(u64, usize)> =
            (0..p.len()).filter(|&k| p.history[k].active).map(|k| (key(p.end1[k], p.end2[k]), k)).collect();
        contacts.sort_unstable();
        for (k, i) in contacts {
            h.word(k);
            h.f(p.history[i].linear.normal);
            h.v(p.history[i].linear.shear);
        }
        let wc = &self.wall_contacts;
        let mut walls: Vec<(u64, usize)> = (0..wc.len())
            .filter(|&c| wc.history[c].count > 0)
            .map(|c| ((s.id[wc.sphere[c] as usize] as u64) << 16 | wc.wall[c] as u64, c))
            .collect();
        walls.sort_unstable();
        for (k, c) in walls {
            h.word(k);
            let wh = &wc.history[c];
            for (key, slot) in wh.keys.iter().zip(wh.active()) {
                h.word(key.0);
                h.f(slot.history.linear.normal);
                h.v(slot.history.linear.shear);
            }
        }
        let c = &self.capsules;
        for k in 0..c.len() {
            h.word(c.id[k] as u64);
            h.v(c.position[k]);
            h.v(c.velocity[k]);
            let q = c.orientation[k];
            h.v(glam::DVec3::new(q.x, q.y, q.z));
            h.f(q.w);
            h.v(c.angular_momentum[k]);
        }
        let cc = &self.capsule_contacts;
        let mut with_spheres: Vec<(u64, usize)> = (0..cc.spheres.capsule.len())
            .filter(|&e| cc.spheres.history[e].history.active)
            .map(|e| ((cc.spheres.capsule[e] as u64) << 32 | s.id[cc.spheres.sphere[e] as usize] as u64, e))
            .collect();
        with_spheres.sort_unstable();
        for (k, e) in with_spheres {
            h.word(k);
            h.f(cc.spheres.history[e].history.linear.normal);
            h.v(cc.spheres.history[e].history.linear.shear);
        }
        for e in 0..cc.pairs.a.len() {
            if cc.pairs.history[e].history.active {
                h.word((cc.pairs.a[e] as u64) << 32 | cc.pairs.b[e] as u64);
                h.f(cc.pairs.history[e].history.linear.normal);
                h.v(cc.pairs.history[e].history.linear.shear);
            }
        }
        for e in 0..cc.walls.capsule.len() {
            let wh = &cc.walls.history[e];
            for k in 0..wh.count as usize {
                h.word((cc.walls.capsule[e] as u64) << 16 | cc.walls.wall[e] as u64);
                h.word(wh.keys[k].0 ^ (wh.parts[k] as u64) << 60);
                h.f(wh.slots[k].history.linear.normal);
                h.v(wh.slots[k].history.linear.shear);
            }
        }
        let b = &self.bonds;
        let mut bonds: Vec<(u64, usize)> = (0..b.len()).map(|k| (key(b.end1[k], b.end2[k]), k)).collect();
        bonds.sort_unstable();
        for (k, i) in bonds {
            h.word(k);
            h.word(match b.status[i] {
                BondStatus::Bonded => 3,
                BondStatus::BrokenTension => 1,
                BondStatus::BrokenShear => 2,
            });
            let l = &b.load[i];
            h.f(l.normal);
            h.v(l.shear);
            h.f(l.twist);
            h.v(l.bend);
        }
        h.finish()
    }
}
