//! What one sample of an experiment gives: the output, and whether the
//! experiment goes on.

use crate::Abort;

/// Where an experiment stands after a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Progress<R> {
    /// It goes on: apply the output and call again next sample.
    Running,
    /// It has ended with its result; the output is the rest value from now
    /// on.
    Done(R),
    /// It has stopped early; the output is the rest value from now on.
    Aborted(Abort),
}

/// One sample of an experiment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<R> {
    /// The output to apply: always finite and within the limits.
    pub output: f32,
    /// Whether the experiment goes on.
    pub progress: Progress<R>,
}
