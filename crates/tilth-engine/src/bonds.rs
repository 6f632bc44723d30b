//! Parallel bonds: their own persistent list, born at installation, dying only by failure.

use crate::law::parallel_bond::{BondLoad, Failure};
use glam::DVec3;

/// PFC `pb_state` of an installed bond (0, "never bonded", is simply not in the list).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BondStatus {
    Bonded,
    BrokenTension,
    BrokenShear,
}

impl BondStatus {
    /// PFC's `pb_state` number: 3 bonded, 1 broken in tension, 2 broken in shear.
    pub fn pfc_state(self) -> u8 {
        match self {
            BondStatus::Bonded => 3,
            BondStatus::BrokenTension => 1,
            BondStatus::BrokenShear => 2,
        }
    }
}

/// One bond failure, as logged.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondBreak {
    pub time: f64,
    pub position: DVec3,
    pub mode: Failure,
    /// Stable ids of the two spheres.
    pub ids: (u32, u32),
}

/// Per-body lists of the pairs (or bonds) a body takes part in: entry = index << 1 | end,
/// end 1 → 0, end 2 → 1. Entries of a body are in ascending index order, which fixes the
/// order in which forces are summed.
#[derive(Clone, Debug, Default)]
pub struct Adjacency {
    pub start: Vec<u32>,
    pub entries: Vec<u32>,
}

impl Adjacency {
    pub fn build(&mut self, bodies: usize, end1: &[u32], end2: &[u32]) {
        self.start.clear();
        self.start.resize(bodies + 1, 0);
        for k in 0..end1.len() {
            self.start[end1[k] as usize + 1] += 1;
            self.start[end2[k] as usize + 1] += 1;
        }
        for b in 0..bodies {
            self.start[b + 1] += self.start[b];
        }
        self.entries.clear();
        self.entries.resize(2 * end1.len(), 0);
        let mut fill: Vec<u32> = self.start[..bodies].to_vec();
        for k in 0..end1.len() {
            let a = end1[k] as usize;
            self.entries[fill[a] as usize] = (k as u32) << 1;
            fill[a] += 1;
            let b = end2[k] as usize;
            self.entries[fill[b] as usize] = (k as u32) << 1 | 1;
            fill[b] += 1;
        }
    }

    #[inline]
    pub fn of(&self, body: usize) -> &[u32] {
        if body + 1 >= self.start.len() {
            return &[];
        }
        &self.entries[self.start[body] as usize..self.start[body + 1] as usize]
    }

    /// Index of the entry joining `a` and `b`, if any.
    #[inline]
    pub fn find(&self, a: u32, b: u32, end1: &[u32], end2: &[u32]) -> Option<usize> {
        self.of(a as usize).iter().find_map(|&e| {
            let k = (e >> 1) as usize;
            let other = if e & 1 == 0 { end2[k] } else { end1[k] };
            (other == b).then_some(k)
        })
    }
}

/// `v[i] = old v[order[i]]`: a column of a structure of arrays reordered (or thinned).
pub(crate) fn pick<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
    *v = order.iter().map(|&k| v[k].clone()).collect();
}

/// All installed bonds (structure of arrays). Ends are sphere slots; end 1 has the lower
/// stable id. A bond is evaluated together with the linear part of its sphere pair (the
/// pair list always holds every intact bond's pair), sharing its geometry and normal.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Bonds {
    pub end1: Vec<u32>,
    pub end2: Vec<u32>,
    pub model: Vec<u16>,
    pub status: Vec<BondStatus>,
    pub load: Vec<BondLoad>,
    #[serde(skip)]
    pub(crate) fresh: Vec<Option<Failure>>,
    #[serde(skip)]
    pub(crate) adjacency: Adjacency,
}

impl Bonds {
    pub fn len(&self) -> usize {
        self.end1.len()
    }

    pub fn is_empty(&self) -> bool {
        self.end1.is_empty()
    }

    pub fn intact(&self) -> usize {
        self.status.iter().filter(|s| **s == BondStatus::Bonded).count()
    }

    pub fn broken_tension(&self) -> usize {
        self.status.iter().filter(|s| **s == BondStatus::BrokenTension).count()
    }

    pub fn broken_shear(&self) -> usize {
        self.status.iter().filter(|s| **s == BondStatus::BrokenShear).count()
    }

    pub(crate) fn push(&mut self, end1: u32, end2: u32, model: u16) {
        self.end1.push(end1);
        self.end2.push(end2);
        self.model.push(model);
        self.status.push(BondStatus::Bonded);
        self.load.push(BondLoad::default());
        self.fresh.push(None);
    }

    /// Keeps the bonds whose ends both survive; `new_slot[old]` is the new slot or `u32::MAX`.
    /// The kept bonds are re-sorted by the slots of (end 1, end 2), end 1 being the lower
    /// stable id as in the pair list, which is grouped by its end-1 slot: the pair kernel
    /// then reads bond data in sequence. (Sorted by lower and higher slot, as before, the
    /// bonds whose end 1 had the higher slot once the spheres were reordered were read out
    /// of sequence.)
    pub(crate) fn remap(&mut self, new_slot: &[u32], bodies: usize) {
        let slot = |e: u32| new_slot[e as usize];
        let mut keep: Vec<(u32, u32, usize)> = (0..self.len())
            .filter(|&k| slot(self.end1[k]) != u32::MAX && slot(self.end2[k]) != u32::MAX)
            .map(|k| (slot(self.end1[k]), slot(self.end2[k]), k))
            .collect();
        keep.sort_unstable();
        let order: Vec<usize> = keep.into_iter().map(|(_, _, k)| k).collect();
        pick(&mut self.end1, &order);
        pick(&mut self.end2, &order);
        pick(&mut self.model, &order);
        pick(&mut self.status, &order);
        pick(&mut self.load, &order);
        pick(&mut self.fresh, &order);
        for e in self.end1.iter_mut().chain(self.end2.iter_mut()) {
            *e = new_slot[*e as usize];
        }
        self.adjacency.build(bodies, &self.end1, &self.end2);
    }
}
