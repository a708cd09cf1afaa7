//! A thread's spare buffers: the largest few handed back, lent to the thread's next takers.
//!
//! A flight's long buffers (its log, the metrics' input columns) are tens of MB of fresh pages;
//! faulting them in again for every flight of a loop, a batch or a benchmark costs more than
//! filling them. A buffer dropped goes to one of its thread's `SPARES_PER_THREAD` slots (a
//! smaller one there makes room for it); the next flights on the thread take them, already
//! mapped. Four slots: flights in lanes come four at a time, each with its log and its columns
//! (with one slot, three of every four fresh buffers were faulted in again). During the thread's
//! teardown, or if the slots are busy, nothing is lent or kept: the buffer is simply allocated or
//! freed.

use std::cell::RefCell;
use std::thread::LocalKey;

/// Spare buffers kept per thread and kind.
pub(crate) const SPARES_PER_THREAD: usize = 4;

/// A thread's spare buffers of one kind.
pub(crate) type Spare<T> = LocalKey<RefCell<Vec<T>>>;

/// Takes the smallest of the thread's spares that `fits` accepts (by `size`), if any.
pub(crate) fn take<T>(spare: &'static Spare<T>, fits: impl Fn(&T) -> bool, size: impl Fn(&T) -> usize) -> Option<T> {
    spare
        .try_with(|cell| {
            let mut slots = cell.try_borrow_mut().ok()?;
            let (i, _) = slots.iter().enumerate().filter(|(_, v)| fits(v)).min_by_key(|(_, v)| size(v))?;
            Some(slots.swap_remove(i))
        })
        .ok()
        .flatten()
}

/// Keeps `v` as one of the thread's spares: in a free slot, or in place of the smallest one if
/// that is smaller (by `size`).
pub(crate) fn give_back<T>(spare: &'static Spare<T>, v: T, size: impl Fn(&T) -> usize) {
    let _ = spare.try_with(|cell| {
        if let Ok(mut slots) = cell.try_borrow_mut() {
            if slots.len() < SPARES_PER_THREAD {
                slots.push(v);
            } else if let Some((i, _)) = slots.iter().enumerate().min_by_key(|(_, s)| size(s)) {
                if size(&slots[i]) < size(&v) {
                    slots[i] = v;
                }
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        static BUFFERS: RefCell<Vec<Vec<u8>>> = const { RefCell::new(Vec::new()) };
    }

    #[test]
    fn the_largest_spares_are_kept_and_the_smallest_fitting_one_lent() {
        for n in [10, 40, 20, 30, 5, 50] {
            give_back(&BUFFERS, Vec::with_capacity(n), Vec::capacity);
        }
        let mut kept: Vec<usize> = BUFFERS.with(|b| b.borrow().iter().map(Vec::capacity).collect());
        kept.sort();
        assert_eq!(kept, [20, 30, 40, 50], "four kept, the smallest ones dropped");
        let lent = take(&BUFFERS, |v| v.capacity() >= 25, Vec::capacity).map(|v| v.capacity());
        assert_eq!(lent, Some(30), "the smallest that fits");
        assert!(take(&BUFFERS, |v| v.capacity() >= 60, Vec::capacity).is_none());
        assert_eq!(BUFFERS.with(|b| b.borrow().len()), 3);
    }
}
