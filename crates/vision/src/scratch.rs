//! Per-thread scratch buffers that survive re-entrancy.

use std::cell::RefCell;
use std::thread::LocalKey;

/// Runs `f` on this thread's scratch buffer, or on a fresh one when that buffer is in use.
/// It can be: a rayon worker waiting inside a parallel loop of one frame steals and runs work
/// of another frame, on the same thread, while the first still holds the buffer.
pub fn with_scratch<T: Default, R>(
    key: &'static LocalKey<RefCell<T>>,
    f: impl FnOnce(&mut T) -> R,
) -> R {
    key.with(|cell| match cell.try_borrow_mut() {
        Ok(mut s) => f(&mut s),
        Err(_) => f(&mut T::default()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        static BUF: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
    }

    #[test]
    fn nested_use_on_one_thread_gets_a_fresh_buffer() {
        // What a rayon worker does when it steals another frame's work inside a borrow: the
        // RefCell would panic ("already borrowed"); the nested call works on its own buffer.
        let n = with_scratch(&BUF, |outer| {
            outer.push(1);
            let inner = with_scratch(&BUF, |inner| {
                assert!(inner.is_empty());
                inner.push(2);
                inner.len()
            });
            inner + outer.len()
        });
        assert_eq!(n, 2);
        // The thread's own buffer is kept for the next call.
        with_scratch(&BUF, |again| assert_eq!(again.as_slice(), &[1]));
    }
}
