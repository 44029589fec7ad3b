//! Which station labels the 3D view draws, and where: the stations that
//! matter now (the current one, the one in view, their leg neighbours,
//! those with alarms) always; the others only where their label meets no
//! label already placed (a screen-space collision test, four places tried
//! around each station), the trip's own and the newest first. Pure layout
//! in egui points; drawing is the view's.

use egui::{Pos2, Rect, Vec2};

/// A label the view would like to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wanted {
    /// The station's index in the scene.
    pub index: usize,
    /// Where the station is on screen.
    pub at: Pos2,
    /// The label's size.
    pub size: Vec2,
    /// Drawn whatever it covers (in the best of its four places).
    pub always: bool,
    /// Lower first: which labels get their place before the others.
    pub rank: (u8, i64),
}

/// How far a label sits from its station, points.
const OFFSET: f32 = 7.0;
/// Room kept between two labels, points.
const PAD: f32 = 2.0;

/// The four places a label may take around its station: above right
/// first, then above left, below right, below left.
fn places(w: &Wanted) -> [Rect; 4] {
    let (p, s) = (w.at, w.size);
    [
        Rect::from_min_size(Pos2::new(p.x + OFFSET, p.y - OFFSET - s.y), s),
        Rect::from_min_size(Pos2::new(p.x - OFFSET - s.x, p.y - OFFSET - s.y), s),
        Rect::from_min_size(Pos2::new(p.x + OFFSET, p.y + OFFSET), s),
        Rect::from_min_size(Pos2::new(p.x - OFFSET - s.x, p.y + OFFSET), s),
    ]
}

/// Places the labels inside `within`: returns (index, where) for those
/// drawn, in the order they were placed.
pub fn place(mut wanted: Vec<Wanted>, within: Rect) -> Vec<(usize, Rect)> {
    wanted.sort_by_key(|w| (!w.always, w.rank));
    let mut placed: Vec<(usize, Rect)> = Vec::with_capacity(wanted.len().min(256));
    let free = |r: &Rect, placed: &[(usize, Rect)]| {
        within.contains_rect(*r) && !placed.iter().any(|(_, q)| q.expand(PAD).intersects(*r))
    };
    for w in &wanted {
        let spots = places(w);
        let spot = spots
            .iter()
            .find(|r| free(r, &placed))
            .copied()
            .or_else(|| {
                // One that must be drawn goes where it overlaps least.
                w.always.then(|| {
                    let cover = |r: &Rect| {
                        placed
                            .iter()
                            .map(|(_, q)| q.intersect(*r).area().max(0.0))
                            .sum::<f32>()
                            + if within.contains_rect(*r) { 0.0 } else { 1e6 }
                    };
                    spots
                        .iter()
                        .copied()
                        .min_by(|a, b| cover(a).total_cmp(&cover(b)))
                        .unwrap_or(spots[0])
                })
            });
        if let Some(r) = spot {
            placed.push((w.index, r));
        }
    }
    placed
}

/// How many pairs of the labels overlap one another.
pub fn overlapping_pairs(labels: &[Rect]) -> usize {
    let mut n = 0;
    for (k, a) in labels.iter().enumerate() {
        n += labels[k + 1..].iter().filter(|b| a.intersects(**b)).count();
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wanted(index: usize, x: f32, y: f32, always: bool) -> Wanted {
        Wanted {
            index,
            at: Pos2::new(x, y),
            size: Vec2::new(40.0, 14.0),
            always,
            rank: (if always { 0 } else { 4 }, -(index as i64)),
        }
    }

    #[test]
    fn a_crowd_of_stations_gets_labels_that_do_not_overlap() {
        let within = Rect::from_min_size(Pos2::ZERO, Vec2::splat(400.0));
        // Forty stations within a few points of each other.
        let crowd: Vec<Wanted> = (0..40)
            .map(|i| {
                wanted(
                    i,
                    200.0 + (i % 7) as f32 * 3.0,
                    200.0 + (i / 7) as f32 * 3.0,
                    false,
                )
            })
            .collect();
        let placed = place(crowd, within);
        assert!(placed.len() >= 4 && placed.len() < 40, "{}", placed.len());
        let rects: Vec<Rect> = placed.iter().map(|(_, r)| *r).collect();
        assert_eq!(overlapping_pairs(&rects), 0);
        assert!(rects.iter().all(|r| within.contains_rect(*r)));
    }

    #[test]
    fn the_stations_that_matter_are_labelled_even_in_a_crowd() {
        let within = Rect::from_min_size(Pos2::ZERO, Vec2::splat(400.0));
        let mut crowd: Vec<Wanted> = (0..30)
            .map(|i| wanted(i, 200.0 + (i % 5) as f32, 200.0, false))
            .collect();
        crowd.push(wanted(100, 201.0, 201.0, true));
        crowd.push(wanted(101, 202.0, 199.0, true));
        let placed = place(crowd, within);
        for must in [100, 101] {
            assert!(placed.iter().any(|(i, _)| *i == must), "{must} labelled");
        }
        // The two that must be drawn took different places.
        let a = placed.iter().find(|(i, _)| *i == 100).unwrap().1;
        let b = placed.iter().find(|(i, _)| *i == 101).unwrap().1;
        assert!(!a.intersects(b));
    }
}
