//! Planner ids (u64) to dense node indices (u32).
//!
//! While ids arrive as 0, 1, 2, ... (OMPL's vertex indices, most planners' counters) the
//! map is the identity and costs nothing; the first other id turns it into an
//! open-addressing table with the key inline, so that a lookup is one cache line.

use serde::{Deserialize, Serialize};

pub(crate) const EMPTY: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(crate) struct Slot {
    pub(crate) key: u64,
    pub(crate) index: u32,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct IdMap {
    /// Ids so far equal indices; `slots` is unused.
    pub(crate) identity: bool,
    pub(crate) len: u32,
    pub(crate) slots: Vec<Slot>,
    pub(crate) shift: u32,
    /// Ids announced by `reserve`, for sizing the table once when it is first needed.
    #[serde(default)]
    pub(crate) reserved: usize,
}

#[inline]
fn hash(key: u64, shift: u32) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> shift) as usize
}

impl IdMap {
    pub(crate) fn new() -> Self {
        Self {
            identity: true,
            len: 0,
            slots: Vec::new(),
            shift: 64,
            reserved: 0,
        }
    }

    #[inline]
    pub(crate) fn get(&self, id: u64) -> Option<u32> {
        if self.identity {
            return (id < self.len as u64).then_some(id as u32);
        }
        let mask = self.slots.len() - 1;
        let mut at = hash(id, self.shift);
        loop {
            let slot = self.slots[at];
            if slot.index == EMPTY {
                return None;
            }
            if slot.key == id {
                return Some(slot.index);
            }
            at = (at + 1) & mask;
        }
    }

    /// Hints the cache about a coming `get(id)`.
    #[inline]
    pub(crate) fn prefetch(&self, id: u64) {
        if !self.identity && !self.slots.is_empty() {
            prefetch(&self.slots[hash(id, self.shift)]);
        }
    }

    /// Adds `id` with the next index; the caller has checked that it is absent.
    pub(crate) fn push(&mut self, id: u64) {
        let index = self.len;
        if self.identity {
            if id == index as u64 {
                self.len += 1;
                return;
            }
            self.identity = false;
            let wanted = (index as usize + 1).max(self.reserved);
            self.rehash((wanted * 2).next_power_of_two().max(16));
            for existing in 0..index {
                self.place(existing as u64, existing);
            }
        } else if (index as usize + 1) * 2 > self.slots.len() {
            self.rehash(self.slots.len() * 2);
        }
        self.place(id, index);
        self.len += 1;
    }

    /// Room for `total` ids without growing the table again.
    pub(crate) fn reserve(&mut self, total: usize) {
        self.reserved = self.reserved.max(total);
        if !self.identity && total * 2 > self.slots.len() {
            self.rehash((total * 2).next_power_of_two());
        }
    }

    fn rehash(&mut self, capacity: usize) {
        let mut slots = Vec::with_capacity(capacity);
        // Advise before the first touch, or the pages are already small ones.
        advise_huge_pages(slots.spare_capacity_mut());
        slots.resize(
            capacity,
            Slot {
                key: 0,
                index: EMPTY,
            },
        );
        let old = std::mem::replace(&mut self.slots, slots);
        self.shift = 64 - capacity.trailing_zeros();
        for slot in old.into_iter().filter(|s| s.index != EMPTY) {
            self.place(slot.key, slot.index);
        }
    }

    fn place(&mut self, id: u64, index: u32) {
        let mask = self.slots.len() - 1;
        let mut at = hash(id, self.shift);
        while self.slots[at].index != EMPTY {
            at = (at + 1) & mask;
        }
        self.slots[at] = Slot { key: id, index };
    }
}

/// Asks the kernel for transparent huge pages under a large table: its random probes then
/// miss the TLB far less often (measured: the id lookups are the insert path's main cost).
pub(crate) fn advise_huge_pages<T>(items: &[T]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = std::mem::size_of_val(items);
        if bytes < 2 * HUGE {
            return;
        }
        let start = items.as_ptr() as usize;
        let aligned = start.next_multiple_of(HUGE);
        let end = (start + bytes) / HUGE * HUGE;
        if end > aligned {
            // SAFETY: the range lies inside the slice's allocation; MADV_HUGEPAGE only
            // changes how the kernel backs it, never its contents.
            unsafe {
                libc::madvise(
                    aligned as *mut libc::c_void,
                    end - aligned,
                    libc::MADV_HUGEPAGE,
                );
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = items;
}

/// `Vec::reserve`, with huge pages advised for the new room before it is touched.
pub(crate) fn reserve_huge<T>(items: &mut Vec<T>, additional: usize) {
    items.reserve(additional);
    advise_huge_pages(items.spare_capacity_mut());
}

#[inline(always)]
pub(crate) fn prefetch<T>(item: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: prefetching is a hint; it reads nothing and cannot fault.
    unsafe {
        std::arch::x86_64::_mm_prefetch(
            item as *const T as *const i8,
            std::arch::x86_64::_MM_HINT_T0,
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = item;
}

#[cfg(test)]
mod tests {
    use super::IdMap;

    #[test]
    fn identity_then_table() {
        let mut m = IdMap::new();
        for i in 0..5 {
            m.push(i);
        }
        assert_eq!(m.get(3), Some(3));
        assert_eq!(m.get(5), None);
        m.push(1 << 40);
        for i in 0..5 {
            m.push(1000 + i);
        }
        assert_eq!(m.get(1 << 40), Some(5));
        assert_eq!(m.get(1002), Some(8));
        assert_eq!(m.get(2), Some(2));
        assert_eq!(m.get(7), None);
        for i in 0..10_000u64 {
            m.push(i.wrapping_mul(0x1234_5678_9abc_def1) | 1 << 63);
        }
        assert_eq!(
            m.get(77u64.wrapping_mul(0x1234_5678_9abc_def1) | 1 << 63),
            Some(11 + 77)
        );
    }
}
