//! How a reconstruction tells its caller where it stands, and how the
//! caller stops it: every stage reports its start and its end, and the
//! voxelising (per station) and the meshing (per 1,024 blocks) their steps,
//! to one callback, whose answer ([`Flow`]) says whether to go on; a stop
//! takes effect at the next report, so a sparse factorisation under way
//! (seconds on a large mesh) runs to its end first. The crate reads no
//! clock: a caller that wants each stage's time takes it between
//! [`Progress::Started`] and [`Progress::Finished`].

use std::fmt;

/// A stage of the reconstruction, within its pass (one pass per voxel
/// size, coarse to fine).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Stage {
    /// Setting the voxels inside any turtle.
    Voxelise {
        /// Which pass (0 is the first voxel size).
        pass: usize,
    },
    /// Meshing the boundary of the set voxels.
    Mesh {
        /// Which pass.
        pass: usize,
    },
    /// Assigning mesh vertices to splay points (f and f⁻¹).
    Constrain {
        /// Which pass.
        pass: usize,
    },
    /// A biharmonic solve (`round` 0 is Constraint 1 alone; each later
    /// round adds Constraint 2's pins).
    Deform {
        /// Which pass.
        pass: usize,
        /// Which solve of the pass.
        round: usize,
    },
    /// Carrying the coarse mesh's deformation to the fine mesh, and the
    /// fine mesh's local solves onto the splay points.
    Carry {
        /// Which pass.
        pass: usize,
    },
    /// Relaxing the model where it cuts through itself.
    Untangle {
        /// Which pass.
        pass: usize,
    },
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Stage::Voxelise { pass } => write!(f, "voxelising (pass {})", pass + 1),
            Stage::Mesh { pass } => write!(f, "meshing (pass {})", pass + 1),
            Stage::Constrain { pass } => write!(f, "constraining (pass {})", pass + 1),
            Stage::Deform { pass, round } => {
                write!(f, "deforming (pass {}, solve {})", pass + 1, round + 1)
            }
            Stage::Carry { pass } => write!(f, "carrying the deformation (pass {})", pass + 1),
            Stage::Untangle { pass } => write!(f, "untangling (pass {})", pass + 1),
        }
    }
}

/// What a stage reports.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Progress {
    /// The stage starts.
    Started(Stage),
    /// `done` of `total` units of the stage's work are done.
    Step {
        /// The stage.
        stage: Stage,
        /// Units done.
        done: u64,
        /// Units in all.
        total: u64,
    },
    /// The stage ended; `bytes` is about how much memory what it built
    /// holds.
    Finished {
        /// The stage.
        stage: Stage,
        /// About how many bytes what it built holds.
        bytes: u64,
    },
}

/// The callback's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop as soon as possible; the call returns
    /// [`crate::ReconstructError::Cancelled`].
    Stop,
}

/// The callback a reconstruction reports to.
pub type Callback<'a> = dyn FnMut(Progress) -> Flow + 'a;

/// Reports `p`, turning a [`Flow::Stop`] into the stage's cancel error.
pub(crate) fn report(cb: &mut Callback<'_>, p: Progress) -> Result<(), crate::ReconstructError> {
    let stage = match p {
        Progress::Started(s)
        | Progress::Step { stage: s, .. }
        | Progress::Finished { stage: s, .. } => s,
    };
    match cb(p) {
        Flow::Continue => Ok(()),
        Flow::Stop => Err(crate::ReconstructError::Cancelled { stage }),
    }
}
