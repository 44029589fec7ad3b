//! Outlier candidates scored against the simulator's ground truth: the
//! synthetic caves inject long shots (through a water drop, 1.5–3× the
//! wall's distance) and short ones (on the surveyor or a rope, 0.2–0.6 m)
//! and say which they are. At least 90 % of them must be flagged as spikes
//! and no more than 2 % of all splays flagged in total.

use std::collections::BTreeSet;

mod synthetic_support;

use distox_sim::synthetic::{CaveSpec, Quality, SyntheticCave};
use hedgehog::geometry::checks::{CheckOptions, FindingKind, check};
use hedgehog::geometry::hedgehog::Hedgehogs;

/// The hedgehogs of a synthetic cave at its true station positions; each
/// splay's shot id is its index in `cave.shots`.
fn hedgehogs(cave: &SyntheticCave) -> Hedgehogs {
    synthetic_support::hedgehogs(cave)
}

/// (outliers injected, of them flagged, splays, flagged in all): every
/// `outlier` finding of the checks counts.
fn score(spec: &CaveSpec) -> (usize, usize, usize, usize) {
    let cave = spec.generate().unwrap();
    let hh = hedgehogs(&cave);
    let truth: BTreeSet<i64> = cave.outliers.iter().map(|&i| i as i64).collect();
    let splays = hh.stations.values().map(|h| h.splays.len()).sum();
    let report = check(&hh, &CheckOptions::default());
    let flagged: BTreeSet<i64> = report
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Outlier)
        .map(|f| f.shot.expect("an outlier names its shot"))
        .collect();
    let hit = truth.intersection(&flagged).count();
    (truth.len(), hit, splays, flagged.len())
}

#[test]
fn spikes_find_nine_in_ten_injected_outliers_and_flag_under_two_percent() {
    let (mut injected, mut hit, mut splays, mut flagged) = (0, 0, 0, 0);
    for seed in 1..=12 {
        for quality in [Quality::Good, Quality::Bad] {
            let spec = CaveSpec {
                seed,
                quality,
                outlier_rate: 0.01,
                ..Default::default()
            };
            let s = score(&spec);
            eprintln!("seed {seed} {quality:?}: {s:?}");
            injected += s.0;
            hit += s.1;
            splays += s.2;
            flagged += s.3;
        }
    }
    eprintln!("injected {injected}, flagged {hit} of them; {flagged} of {splays} splays flagged");
    assert!(injected >= 100, "enough outliers to score: {injected}");
    assert!(hit * 10 >= injected * 9, "recall {hit}/{injected}");
    assert!(flagged * 50 <= splays, "flagged {flagged} of {splays}");
}
