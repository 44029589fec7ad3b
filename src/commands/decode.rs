//! `hedgehog decode`: packets as hex lines on standard input, decoded to
//! JSON lines on standard output (`hedgehog::decode` does the work).

use std::io::{self, BufWriter};
use std::process::ExitCode;

use anyhow::Context;

use crate::cli::DecodeArgs;

/// Decodes standard input; exit code 1 when any line failed.
pub fn run(args: DecodeArgs) -> anyhow::Result<ExitCode> {
    let DecodeArgs { model } = args;
    let stdin = io::stdin().lock();
    let stdout = BufWriter::new(io::stdout().lock());
    let summary = hedgehog::decode::run(model, stdin, stdout).context("decoding standard input")?;
    if summary.failed > 0 {
        eprintln!(
            "hedgehog decode: {} of {} packet lines failed",
            summary.failed,
            summary.failed + summary.decoded
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
