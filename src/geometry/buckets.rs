//! Putting items in the order of small integer keys (a counting sort):
//! what the caps' sweep uses to sort splay directions into cube-map cells,
//! and the extended hedgehogs to put a viewer's sight lines in direction
//! order. No I/O.

/// `items` in the order of their keys (each below `keys`), those with one
/// key in the order they came, and where each key's run starts: key `k`'s
/// items are `sorted[start[k]..start[k + 1]]`.
pub(super) fn by_key<T: Copy>(
    items: &[T],
    keys: usize,
    key: impl Fn(&T) -> usize,
) -> (Vec<T>, Vec<usize>) {
    let mut start = vec![0usize; keys + 1];
    for item in items {
        start[key(item) + 1] += 1;
    }
    for k in 0..keys {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    // Every place is written below; the copy only gives them a value.
    let mut sorted = items.to_vec();
    for item in items {
        let at = &mut fill[key(item)];
        sorted[*at] = *item;
        *at += 1;
    }
    (sorted, start)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_come_in_key_order_ties_in_their_own_order_with_each_keys_run() {
        let items = [(3, 'a'), (0, 'b'), (3, 'c'), (1, 'd'), (0, 'e')];
        let (sorted, start) = by_key(&items, 5, |i| i.0);
        assert_eq!(sorted, [(0, 'b'), (0, 'e'), (1, 'd'), (3, 'a'), (3, 'c')]);
        assert_eq!(start, [0, 2, 3, 3, 5, 5]);
        let (none, start) = by_key(&[] as &[(usize, char)], 2, |i| i.0);
        assert!(none.is_empty());
        assert_eq!(start, [0, 0, 0]);
    }
}
