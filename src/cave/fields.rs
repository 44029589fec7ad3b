//! The fields of a check's scope, kept by whoever runs the check: one
//! [`PieceChecks`] (a field per piece of the network) built from the
//! scope's hedgehogs and given each new splay one by one.
//!
//! A [`CaveModel`](super::CaveModel) says what changed for its fields as
//! [`FieldChange`]s: a new [`CheckFields`] to start from (at its first
//! read, after every rebuild), then the new splays of the scope, in the
//! order it took them. The model keeps the fields itself for `hedgehog
//! check` and the exports ([`CaveModel::fields`](super::CaveModel::fields));
//! the live view's check thread keeps them instead
//! ([`CaveModel::take_field_changes`](super::CaveModel::take_field_changes)):
//! it owns them, takes the splays that came while it was checking before
//! its next report, and nothing else holds them, so the live view never
//! shares a field between threads nor copies one.
//!
//! [`CheckFields`] is lazy: taking a change costs a push; the fields are
//! built, or given the splays that came since, when they are next asked
//! for ([`CheckFields::fields`]), unless one by one would cost more than
//! building them (see there). No I/O.

use glam::DVec3;

use crate::geometry::checks::{CheckOptions, PieceChecks};
use crate::geometry::hedgehog::{Hedgehog, Hedgehogs, SplayVector};

/// A new splay of the check's scope: its station, the station's position
/// (in its piece's frame) and the splay.
#[derive(Debug, Clone, PartialEq)]
pub struct NewSplay {
    /// The station it was shot from.
    pub station: String,
    /// The station's position.
    pub position: DVec3,
    /// The splay, as a vector from the station.
    pub splay: SplayVector,
}

/// What changed for the fields of a model's check, in order.
#[derive(Debug, Clone)]
pub enum FieldChange {
    /// Start again from these (the model was read again, or its fields
    /// are kept somewhere new).
    Start(Box<CheckFields>),
    /// New splays of the scope, in the order the model took them.
    Splays(Vec<NewSplay>),
}

/// What a keeper of fields has done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FieldCounts {
    /// Fields built from their hedgehogs ([`PieceChecks::new`]).
    pub builds: u64,
    /// Splays given to the fields one by one ([`PieceChecks::add_splay`]).
    pub splays_added: u64,
}

impl std::ops::AddAssign for FieldCounts {
    fn add_assign(&mut self, o: FieldCounts) {
        self.builds += o.builds;
        self.splays_added += o.splays_added;
    }
}

/// The fields of a check's scope and what they have not taken yet (see
/// the module docs).
#[derive(Debug, Clone)]
pub struct CheckFields {
    opts: CheckOptions,
    /// The scope's hedgehogs with every splay taken so far: what the
    /// fields are built from when they must be.
    hedgehogs: Hedgehogs,
    /// The fields, once built.
    fields: Option<PieceChecks>,
    /// Splays taken since the fields were last brought up to date.
    pending: Vec<NewSplay>,
    counts: FieldCounts,
}

impl CheckFields {
    /// Fields of these hedgehogs, not built yet.
    pub fn new(hedgehogs: Hedgehogs, opts: CheckOptions) -> CheckFields {
        CheckFields {
            opts,
            hedgehogs,
            fields: None,
            pending: Vec::new(),
            counts: FieldCounts::default(),
        }
    }

    /// Takes a new splay (given to the fields when they are next asked
    /// for).
    pub fn add(&mut self, s: NewSplay) {
        let h = self
            .hedgehogs
            .stations
            .entry(s.station.clone())
            .or_insert_with(|| Hedgehog {
                station: s.station.clone(),
                position: s.position,
                splays: Vec::new(),
                zero_shot: None,
            });
        h.splays.push(s.splay);
        if self.fields.is_some() {
            self.pending.push(s);
        }
    }

    /// Takes one change: a start replaces everything (the counts carry
    /// on), splays are added.
    pub fn take(&mut self, change: FieldChange) {
        match change {
            FieldChange::Start(fresh) => {
                let counts = self.counts;
                *self = *fresh;
                self.counts += counts;
            }
            FieldChange::Splays(v) => {
                for s in v {
                    self.add(s);
                }
            }
        }
    }

    /// The fields, up to date: built now if they were not, else given the
    /// new splays one by one ([`PieceChecks::add_splay`]) — unless that
    /// costs more than building them: each splay costs about a rebuild of
    /// its station's turtle, the fields the sum of every station's, so a
    /// burst whose stations hold more splays between them than the whole
    /// scope (a logger catching up) builds the fields anew.
    pub fn fields(&mut self) -> &PieceChecks {
        let pending = std::mem::take(&mut self.pending);
        if let Some(fields) = &mut self.fields
            && !pending.is_empty()
        {
            let size = |s: &str| self.hedgehogs.stations.get(s).map_or(0, |h| h.splays.len());
            let burst: usize = pending.iter().map(|p| size(&p.station)).sum();
            let total: usize = self
                .hedgehogs
                .stations
                .values()
                .map(|h| h.splays.len())
                .sum();
            let mut added = true;
            if burst <= total {
                for p in &pending {
                    added &= fields.add_splay(&p.station, p.position, p.splay).is_some();
                    self.counts.splays_added += 1;
                }
            }
            if burst > total || !added {
                self.fields = None;
            }
        }
        let opts = &self.opts;
        let hedgehogs = &self.hedgehogs;
        let counts = &mut self.counts;
        self.fields.get_or_insert_with(|| {
            counts.builds += 1;
            PieceChecks::new(hedgehogs, opts)
        })
    }

    /// The fields as they stand, without bringing them up to date (none
    /// before they were first asked for).
    pub fn built(&self) -> Option<&PieceChecks> {
        self.fields.as_ref()
    }

    /// The scope's hedgehogs with every splay taken.
    pub fn hedgehogs(&self) -> &Hedgehogs {
        &self.hedgehogs
    }

    /// The settings.
    pub fn options(&self) -> &CheckOptions {
        &self.opts
    }

    /// What these fields have done (and those they replaced).
    pub fn counts(&self) -> FieldCounts {
        self.counts
    }
}
