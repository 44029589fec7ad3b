//! Mapping a function over a slice on the machine's cores, keeping the
//! order: what the field uses to build turtles, test overlaps and look for
//! visibility on all cores. No shared state between calls, no pool: scoped
//! threads per call, which take the next item not yet taken until none is
//! left (so a thread slowed by other programs on its core, or given the
//! bigger items, does fewer of them).

use std::sync::atomic::{AtomicUsize, Ordering};

/// Maps `f` over `items` on the machine's cores, keeping the order.
pub(super) fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    parallel_map_with(items, || (), |_, item| f(item))
}

/// [`parallel_map`], with a state per thread: made by `init` when the
/// thread starts, handed to `f` with each item the thread takes (what the
/// items of one thread can share and the other threads need not touch).
pub(super) fn parallel_map_with<T: Sync, R: Send, S>(
    items: &[T],
    init: impl Fn() -> S + Sync,
    f: impl Fn(&mut S, &T) -> R + Sync,
) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len().max(1));
    if threads <= 1 || items.len() < 2 {
        let mut state = init();
        return items.iter().map(|item| f(&mut state, item)).collect();
    }
    let (init, f, next) = (&init, &f, &AtomicUsize::new(0));
    let mut slots: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(move || {
                    let mut state = init();
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(item) = items.get(i) else {
                            return done;
                        };
                        done.push((i, f(&mut state, item)));
                    }
                })
            })
            .collect();
        for h in handles {
            // A worker's panic is a bug: pass it on rather than answer for
            // fewer items.
            let done = h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
            for (i, r) in done {
                slots[i] = Some(r);
            }
        }
    });
    slots.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_per_thread_and_the_items_order_kept() {
        let items: Vec<u32> = (0..1000).collect();
        let made = AtomicUsize::new(0);
        let out = parallel_map_with(
            &items,
            || {
                made.fetch_add(1, Ordering::Relaxed);
                0u32
            },
            |taken, &x| {
                *taken += 1;
                (x * 2, *taken)
            },
        );
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(
            out.iter().map(|r| r.0).collect::<Vec<_>>(),
            (0..1000).map(|x| x * 2).collect::<Vec<_>>()
        );
        // One state per thread, not per item, kept from item to item.
        let states = made.load(Ordering::Relaxed);
        assert!(
            states >= 1 && states <= cores.min(items.len()),
            "{states} states"
        );
        assert!(
            out.iter().any(|r| r.1 > 1),
            "no state was kept between items"
        );
    }
}
