//! Mapping a function over a slice on the machine's cores, keeping the
//! order: what the field uses to build turtles, test overlaps and look for
//! visibility on all cores. No shared state between calls, no pool: scoped
//! threads per call, which take the next item not yet taken until none is
//! left (so a thread slowed by other programs on its core, or given the
//! bigger items, does fewer of them).

use std::sync::atomic::{AtomicUsize, Ordering};

/// Maps `f` over `items` on the machine's cores, keeping the order.
pub(super) fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len().max(1));
    if threads <= 1 || items.len() < 2 {
        return items.iter().map(f).collect();
    }
    let (f, next) = (&f, &AtomicUsize::new(0));
    let mut slots: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(move || {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(item) = items.get(i) else {
                            return done;
                        };
                        done.push((i, f(item)));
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
