//! The reconstruction's one error type: what went wrong and where (which
//! station, splay, pass or stage), raised before long work wherever the
//! input or the options already tell.

use thiserror::Error;

use crate::progress::Stage;

/// Why a reconstruction did not produce a model.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ReconstructError {
    /// No station has a turtle with a face: nothing encloses a volume.
    #[error("no station has a closed turtle: nothing to reconstruct")]
    NoStation,
    /// A station's position or turtle is unusable.
    #[error("station {station}: {what}")]
    BadStation {
        /// Index of the station in the input.
        station: usize,
        /// What is wrong with it.
        what: String,
    },
    /// A splay point is unusable.
    #[error("splay {splay}: {what}")]
    BadSplay {
        /// Index of the splay point in the input.
        splay: usize,
        /// What is wrong with it.
        what: String,
    },
    /// No voxel sizes given, or one is not a positive finite length.
    #[error("voxel sizes must be positive lengths in metres, got {sizes:?}")]
    BadVoxel {
        /// The sizes as given.
        sizes: Vec<f64>,
    },
    /// The grid and mesh of a pass would need more memory than allowed:
    /// raised before that pass starts its work.
    #[error(
        "voxel size {voxel} m would need about {estimate_mib} MiB (limit {limit_mib} MiB): use a larger voxel"
    )]
    TooBig {
        /// The pass's voxel size, m.
        voxel: f64,
        /// The estimate, MiB.
        estimate_mib: u64,
        /// The limit, MiB.
        limit_mib: u64,
    },
    /// A voxel index would not fit the grid's coordinates (a point too far
    /// from the origin for this voxel size).
    #[error(
        "station {station} reaches {reach} m from the origin: too far for voxel size {voxel} m"
    )]
    OutOfRange {
        /// Index of the station whose turtle reaches that far.
        station: usize,
        /// How far, m.
        reach: f64,
        /// The voxel size, m.
        voxel: f64,
    },
    /// The voxelised union has no boundary (no voxel set).
    #[error("the voxelised union at {voxel} m is empty: every turtle is thinner than a voxel")]
    EmptyUnion {
        /// The voxel size, m.
        voxel: f64,
    },
    /// The caller's progress callback asked to stop.
    #[error("stopped during {stage}")]
    Cancelled {
        /// The stage that was running.
        stage: Stage,
    },
    /// The deformation's linear system could not be solved.
    #[error("the deformation's system could not be solved: {what}")]
    Solve {
        /// The solver's words.
        what: String,
    },
}
