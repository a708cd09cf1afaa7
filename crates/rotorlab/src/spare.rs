//! A thread's spare buffer: the largest one handed back, lent to the thread's next taker.
//!
//! A flight's long buffers (its log, the metrics' input columns) are tens of MB of fresh pages;
//! faulting them in again for every flight of a loop, a batch or a benchmark costs more than
//! filling them. A buffer dropped goes to its thread's spare slot if larger than the one there;
//! the next flight on the thread takes it, already mapped. During the thread's teardown, or if
//! the slot is busy, nothing is lent or kept: the buffer is simply allocated or freed.

use std::cell::RefCell;
use std::thread::LocalKey;

/// One spare buffer per thread.
pub(crate) type Spare<T> = LocalKey<RefCell<T>>;

/// Takes the thread's spare if `fits` accepts it; otherwise leaves it for a later taker.
pub(crate) fn take<T: Default>(spare: &'static Spare<T>, fits: impl FnOnce(&T) -> bool) -> Option<T> {
    spare
        .try_with(|cell| {
            let mut slot = cell.try_borrow_mut().ok()?;
            fits(&slot).then(|| std::mem::take(&mut *slot))
        })
        .ok()
        .flatten()
}

/// Keeps `v` as the thread's spare if it is larger (by `size`) than the one there.
pub(crate) fn give_back<T>(spare: &'static Spare<T>, v: T, size: impl Fn(&T) -> usize) {
    let _ = spare.try_with(|cell| {
        if let Ok(mut slot) = cell.try_borrow_mut() {
            if size(&slot) < size(&v) {
                *slot = v;
            }
        }
    });
}
